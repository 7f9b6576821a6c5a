// Swimmer task: the reward against Gym v3's formula evaluated on mjData, and
// swimming without contacts. What every task states (spec, model, model
// state, no termination, time limit, reset, determinism) is in
// task_table_test.cc.
#include <mujoco/mujoco.h>

#include <vector>

#include "common/envs/env.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/task_test_util.h"

namespace shrinkrl {
namespace {

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

constexpr int kStateDim = 9;

std::vector<double> Action(int t) { return testing::SineAction(t, 2, 1.2); }

TEST(SwimmerTest, SwimsWithoutContacts) {
  Env env(testing::LoadTaskOrFail("swimmer"), 5, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  for (int t = 0; t < 100; ++t) {
    env.Step(Action(t), s);
    ASSERT_EQ(env.data()->ncon, 0) << "step " << t;
  }
}

// x_vel - 1e-4|clip a|^2, recomputed from mjData.
TEST(SwimmerTest, RewardMatchesTheSimulator) {
  auto task = testing::LoadTaskOrFail("swimmer");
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
        (env.data()->qpos[0] - x_before) / 0.04 - 1e-4 * ctrl;
    ASSERT_NEAR(r.reward, expected, 1e-9) << "step " << t;
  }
}

}  // namespace
}  // namespace shrinkrl
