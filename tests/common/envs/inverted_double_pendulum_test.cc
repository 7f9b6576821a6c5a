// InvertedDoublePendulum task: spec, model, reward/termination against the
// simulator's tip site, reset distribution, determinism.
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "common/envs/env.h"
#include "common/envs/task.h"
#include "common/envs/tasks.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/task_test_util.h"

namespace shrinkrl {
namespace {

// Any MuJoCo error or warning callback fails the test.
const auto* const kMujocoGuard = testing::InstallMujocoGuard();

constexpr int kStateDim = 15;

TEST(InvertedDoublePendulumTest, SpecAndModelHaveGymDimensions) {
  auto task = testing::LoadTaskOrFail("inverted_double_pendulum");
  ASSERT_NE(task, nullptr);
  const TaskSpec& spec = task->spec();
  EXPECT_EQ(spec.obs_dim, 11);
  EXPECT_EQ(spec.act_dim, 1);
  EXPECT_EQ(spec.model_state_dim(), kStateDim);
  EXPECT_EQ(spec.frame_skip, 5);
  EXPECT_EQ(spec.max_episode_steps, 1000);
  EXPECT_EQ(spec.act_low, std::vector<double>{-1.0});
  EXPECT_EQ(spec.act_high, std::vector<double>{1.0});
  const mjModel* m = task->model();
  EXPECT_EQ(m->nq, 3);
  EXPECT_EQ(m->nv, 3);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.01);
  EXPECT_DOUBLE_EQ(task->dt(), 0.05);
  EXPECT_DOUBLE_EQ(m->opt.gravity[0], 1e-5);
  EXPECT_DOUBLE_EQ(m->actuator_gear[0], 500.0);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(m->dof_damping[i], 0.05);
  EXPECT_GE(mj_name2id(m, mjOBJ_SITE, "tip"), 0);
}

TEST(InvertedDoublePendulumTest, StepsWithoutMujocoWarningsOrErrors) {
  auto task = testing::LoadTaskOrFail("inverted_double_pendulum");
  ASSERT_NE(task, nullptr);
  const std::vector<testing::RecordedStep> steps = testing::RecordSteps(
      task, 7, 1.0, 300,
      [](int t) { return std::vector<double>{std::sin(0.37 * t)}; });
  EXPECT_EQ(steps.size(), 300u);
}

// Reward and termination recomputed from mjData (site_xpos, qvel) after each
// step agree with r(s, a, s') and done(s') on the model states.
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
    // Observation layout.
    EXPECT_EQ(s[0], d->qpos[0]);
    EXPECT_EQ(s[1], std::sin(d->qpos[1]));
    EXPECT_EQ(s[4], std::cos(d->qpos[2]));
    EXPECT_EQ(s[6], std::clamp(d->qvel[1], -10.0, 10.0));
    EXPECT_EQ(s[10], std::clamp(d->qfrc_constraint[2], -10.0, 10.0));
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

TEST(InvertedDoublePendulumTest, ResetNoiseFollowsGymDistribution) {
  auto task = testing::LoadTaskOrFail("inverted_double_pendulum");
  ASSERT_NE(task, nullptr);
  Env env(task, 5, 1.0);
  std::vector<double> s(kStateDim);
  double max_q = 0.0;
  double sum_v2 = 0.0;
  const int n = 2000;
  for (int k = 0; k < n; ++k) {
    env.Reset(s);
    const mjData* d = env.data();
    for (int i = 0; i < 3; ++i) {
      EXPECT_LE(std::abs(d->qpos[i]), 0.1);
      max_q = std::max(max_q, std::abs(d->qpos[i]));
      sum_v2 += d->qvel[i] * d->qvel[i];
    }
  }
  EXPECT_GT(max_q, 0.099);
  // qvel ~ 0.1 N(0, 1): variance 0.01 (6000 samples: ~2% standard error).
  EXPECT_NEAR(sum_v2 / (3 * n), 0.01, 0.001);
  Env quiet(task, 5, 0.0);
  quiet.Reset(s);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(quiet.data()->qpos[i], 0.0);
    EXPECT_EQ(quiet.data()->qvel[i], 0.0);
  }
  // Upright at rest: the tip at height 1.2, reward close to its maximum.
  EXPECT_NEAR(s[12], 1.2, 1e-12);
}

TEST(InvertedDoublePendulumTest,
     SameSeedAndActionsGiveBitIdenticalTrajectories) {
  auto task = testing::LoadTaskOrFail("inverted_double_pendulum");
  ASSERT_NE(task, nullptr);
  testing::ExpectBitIdenticalTrajectories(task, 42, 100, [](int t) {
    return std::vector<double>{std::sin(0.2 * t)};
  });
}

}  // namespace
}  // namespace shrinkrl
