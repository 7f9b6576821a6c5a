// HalfCheetah task: the reward against Gym v3's formula evaluated on mjData.
// What every task states (spec, model, model state, no termination, time
// limit, reset, determinism) is in task_table_test.cc.
#include <mujoco/mujoco.h>

#include <vector>

#include "common/envs/env.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/task_test_util.h"

namespace shrinkrl {
namespace {

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

constexpr int kStateDim = 18;

std::vector<double> Action(int t) { return testing::SineAction(t, 6, 1.2); }

// x_vel - 0.1|clip a|^2, recomputed from mjData.
TEST(HalfCheetahTest, RewardMatchesTheSimulator) {
  auto task = testing::LoadTaskOrFail("halfcheetah");
  ASSERT_NE(task, nullptr);
  Env env(task, 11, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  for (int t = 0; t < 1000; ++t) {
    const std::vector<double> a = Action(t);
    const double x_before = env.data()->qpos[0];
    const StepResult r = env.Step(a, s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    const double ctrl =
        testing::SumOfSquares(testing::ClipToActionRange(task->spec(), a));
    const double expected =
        (env.data()->qpos[0] - x_before) / 0.05 - 0.1 * ctrl;
    ASSERT_NEAR(r.reward, expected, 1e-9) << "step " << t;
  }
}

}  // namespace
}  // namespace shrinkrl
