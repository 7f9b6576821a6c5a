// InvertedDoublePendulum task: reward and termination against Gym's formulas
// evaluated on the simulator's tip site, and the tip-height termination.
// What every task states (spec, model, model state, time limit, reset,
// determinism) is in task_table_test.cc.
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

constexpr int kStateDim = 15;

// Reward and termination recomputed from mjData (site_xpos, qvel) after each
// step, over episodes that terminate.
TEST(InvertedDoublePendulumTest, RewardAndTerminationMatchSimulatorState) {
  auto task = testing::LoadTaskOrFail("inverted_double_pendulum");
  ASSERT_NE(task, nullptr);
  Env env(task, 3, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  const int tip = mj_name2id(task->model(), mjOBJ_SITE, "tip");
  int episodes = 0;
  int checked = 0;
  for (int t = 0; t < 400; ++t) {
    const double a = 0.9 * std::sin(0.5 * t);
    StepResult r = env.Step({&a, 1}, s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    const mjData* d = env.data();
    const double x = d->site_xpos[3 * tip];
    const double y = d->site_xpos[3 * tip + 2];
    const double v1 = d->qvel[1];
    const double v2 = d->qvel[2];
    const double expected = 10.0 - (0.01 * x * x + (y - 2) * (y - 2)) -
                            (1e-3 * v1 * v1 + 5e-3 * v2 * v2);
    EXPECT_NEAR(r.reward, expected, 1e-9) << "step " << t;
    EXPECT_EQ(r.terminated, y <= 1.0) << "step " << t;
    ++checked;
    if (r.terminated) {
      ++episodes;
      env.Reset(s);
    }
  }
  EXPECT_GE(episodes, 2);  // The check covered terminating steps too.
  EXPECT_EQ(checked, 400);
}

TEST(InvertedDoublePendulumTest, TerminatesWhenTipAtOrBelowHeightOne) {
  auto task = testing::LoadTaskOrFail("inverted_double_pendulum");
  ASSERT_NE(task, nullptr);
  std::vector<double> s(kStateDim, 0.0);
  s[12] = 1.0;
  EXPECT_TRUE(task->task().Terminated(s));
  s[12] = 1.0 + 1e-12;
  EXPECT_FALSE(task->task().Terminated(s));
  s[12] = NAN;
  EXPECT_TRUE(task->task().Terminated(s));
}

// Upright at rest (noise 0): the tip at height 1.2, the reward close to its
// maximum.
TEST(InvertedDoublePendulumTest, ZeroNoiseResetPutsTheTipAtHeightOnePointTwo) {
  auto task = testing::LoadTaskOrFail("inverted_double_pendulum");
  ASSERT_NE(task, nullptr);
  Env quiet(task, 5, 0.0);
  std::vector<double> s(kStateDim);
  quiet.Reset(s);
  EXPECT_NEAR(s[12], 1.2, 1e-12);
}

}  // namespace
}  // namespace shrinkrl
