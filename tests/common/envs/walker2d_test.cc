// Walker2d task: reward and termination against Gym v3's formulas evaluated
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

std::vector<double> Action(int t) { return testing::SineAction(t, 6, 1.2); }

bool SimHealthy(const mjData* d) {
  return d->qpos[1] > 0.8 && d->qpos[1] < 2.0 && d->qpos[2] > -1.0 &&
         d->qpos[2] < 1.0;
}

// x_vel + 1 - 1e-3|clip a|^2 and is_healthy, recomputed from mjData, over
// several episodes with terminations.
TEST(Walker2dTest, RewardAndTerminationMatchTheSimulator) {
  auto task = testing::LoadTaskOrFail("walker2d");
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

TEST(Walker2dTest, DoneFiresOnEachUnhealthyCondition) {
  auto loaded = testing::LoadTaskOrFail("walker2d");
  ASSERT_NE(loaded, nullptr);
  const Task& walker = loaded->task();
  std::vector<double> healthy(kStateDim, 0.0);
  healthy[0] = 1.25;
  EXPECT_FALSE(walker.Terminated(healthy));
  auto with = [&](int index, double value) {
    std::vector<double> s = healthy;
    s[index] = value;
    return walker.Terminated(s);
  };
  EXPECT_TRUE(with(0, 0.8));
  EXPECT_FALSE(with(0, 0.81));
  EXPECT_TRUE(with(0, 2.0));
  EXPECT_FALSE(with(0, 1.99));
  EXPECT_TRUE(with(1, 1.0));
  EXPECT_TRUE(with(1, -1.0));
  EXPECT_FALSE(with(1, 0.99));
  EXPECT_FALSE(with(8, 10.0));  // Velocities do not matter.
  EXPECT_TRUE(with(0, std::numeric_limits<double>::quiet_NaN()));
}

}  // namespace
}  // namespace shrinkrl
