// InvertedPendulum task: reward and termination against Gym's formulas
// evaluated on mjData, and the non-finite-state termination. What every task
// states (spec, model, model state, time limit, reset, determinism) is in
// task_table_test.cc.
#include <mujoco/mujoco.h>

#include <cmath>
#include <vector>

#include "common/envs/env.h"
#include "common/envs/task.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/task_test_util.h"

namespace shrinkrl {
namespace {

// Any MuJoCo error or warning callback fails the test.
const auto* const kMujocoGuard = testing::InstallMujocoGuard();

// A hand-tuned linear state feedback that balances the pole for 1000 steps
// from a small tilt (found by random search on this model).
double Balance(const std::vector<double>& s) {
  return 1.561 * s[0] + 7.736 * s[1] + 2.268 * s[2] + 1.829 * s[3];
}

// Reward is +1 on every step, the terminating one included; termination is
// |qpos[1]| > 0.2 read from mjData, at exactly the step where it happens.
TEST(InvertedPendulumTest, RewardAndTerminationMatchSimulatorState) {
  auto task = testing::LoadTaskOrFail("inverted_pendulum");
  ASSERT_NE(task, nullptr);
  Env env(task, 3, 1.0);
  std::vector<double> s(4);
  env.Reset(s);
  bool terminated = false;
  for (int t = 0; t < 200 && !terminated; ++t) {
    const double a = 2.0;  // Constant push: the pole falls backwards.
    StepResult r = env.Step({&a, 1}, s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    EXPECT_EQ(r.reward, 1.0);
    const mjData* d = env.data();
    const bool sim_done = !(std::abs(d->qpos[1]) <= 0.2);
    EXPECT_EQ(r.terminated, sim_done) << "step " << t;
    terminated = r.terminated;
  }
  EXPECT_TRUE(terminated);
}

// +1 on each of the 1000 steps of an episode whose pole stays up.
TEST(InvertedPendulumTest, BalancedPoleEarnsOneOnEveryStepOfTheEpisode) {
  auto task = testing::LoadTaskOrFail("inverted_pendulum");
  ASSERT_NE(task, nullptr);
  Env env(task, 11, 1.0);
  std::vector<double> s(4);
  env.Reset(s);
  double total = 0.0;
  for (int t = 0; t < 1000; ++t) {
    const double a = Balance(s);
    StepResult r = env.Step({&a, 1}, s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    ASSERT_FALSE(r.terminated) << "fell at step " << t;
    ASSERT_EQ(r.reward, 1.0) << "step " << t;
    total += r.reward;
  }
  EXPECT_EQ(total, 1000.0);
}

TEST(InvertedPendulumTest, NonFiniteStateTerminates) {
  auto task = testing::LoadTaskOrFail("inverted_pendulum");
  ASSERT_NE(task, nullptr);
  EXPECT_FALSE(task->task().Terminated(std::vector<double>{0.5, 0.1, 3, -2}));
  EXPECT_TRUE(task->task().Terminated(std::vector<double>{0, -0.21, 0, 0}));
  EXPECT_TRUE(task->task().Terminated(std::vector<double>{NAN, 0, 0, 0}));
  EXPECT_TRUE(task->task().Terminated(std::vector<double>{0, 0, INFINITY, 0}));
}

}  // namespace
}  // namespace shrinkrl
