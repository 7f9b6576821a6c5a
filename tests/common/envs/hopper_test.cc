// Hopper task: reward and termination against Gym v3's formulas evaluated
// on mjData, and each unhealthy condition. What every task states (spec,
// model, model state, time limit, reset, determinism) is in
// task_table_test.cc.
#include <mujoco/mujoco.h>

#include <limits>
#include <vector>

#include "common/envs/env.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/task_test_util.h"

namespace shrinkrl {
namespace {

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

constexpr int kStateDim = 18;

std::vector<double> Action(int t) { return testing::SineAction(t, 3, 1.2); }

// Gym v3's is_healthy, from the simulator state.
bool SimHealthy(const mjData* d) {
  for (int i = 2; i < 6; ++i) {
    if (!(d->qpos[i] > -100 && d->qpos[i] < 100)) return false;
  }
  for (int i = 0; i < 6; ++i) {
    if (!(d->qvel[i] > -100 && d->qvel[i] < 100)) return false;
  }
  return d->qpos[1] > 0.7 && d->qpos[2] > -0.2 && d->qpos[2] < 0.2;
}

// x_vel + 1 - 1e-3|clip a|^2 and is_healthy, recomputed from mjData, over
// several episodes with terminations.
TEST(HopperTest, RewardAndTerminationMatchTheSimulator) {
  auto task = testing::LoadTaskOrFail("hopper");
  ASSERT_NE(task, nullptr);
  Env env(task, 11, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  int terminations = 0;
  for (int t = 0; t < 2000; ++t) {
    const std::vector<double> a = Action(t);
    const double x_before = env.data()->qpos[0];
    const StepResult r = env.Step(a, s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    const mjData* d = env.data();
    const double ctrl =
        testing::SumOfSquares(testing::ClipToActionRange(task->spec(), a));
    const double expected = (d->qpos[0] - x_before) / 0.008 + 1.0 - 1e-3 * ctrl;
    ASSERT_NEAR(r.reward, expected, 1e-9) << "step " << t;
    ASSERT_EQ(r.terminated, !SimHealthy(d)) << "step " << t;
    if (r.terminated) {
      ++terminations;
      env.Reset(s);
    }
  }
  EXPECT_GT(terminations, 3);
}

TEST(HopperTest, DoneFiresOnEachUnhealthyCondition) {
  auto loaded = testing::LoadTaskOrFail("hopper");
  ASSERT_NE(loaded, nullptr);
  const Task& hopper = loaded->task();
  std::vector<double> healthy(kStateDim, 0.0);
  healthy[0] = 1.25;
  EXPECT_FALSE(hopper.Terminated(healthy));
  auto with = [&](int index, double value) {
    std::vector<double> s = healthy;
    s[index] = value;
    return hopper.Terminated(s);
  };
  EXPECT_TRUE(with(0, 0.7));  // z not above 0.7.
  EXPECT_FALSE(with(0, 0.71));
  EXPECT_TRUE(with(1, 0.2));  // Torso angle.
  EXPECT_TRUE(with(1, -0.2));
  EXPECT_FALSE(with(1, 0.19));
  EXPECT_TRUE(with(3, 100.0));  // qpos[4] outside (-100, 100).
  // The unclipped velocity decides, not the clipped observation.
  EXPECT_FALSE(with(5 + 2, 10.0));
  EXPECT_TRUE(with(12 + 2, 100.0));
  EXPECT_TRUE(with(12 + 0, -100.0));  // qvel[0] is checked too.
  EXPECT_TRUE(with(0, std::numeric_limits<double>::quiet_NaN()));
}

}  // namespace
}  // namespace shrinkrl
