// InvertedPendulum task: spec, model, reward/termination against the
// simulator, episode limit, reset distribution, determinism.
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

// A hand-tuned linear state feedback that balances the pole for 1000 steps
// from a small tilt (found by random search on this model).
double Balance(const std::vector<double>& s) {
  return 1.561 * s[0] + 7.736 * s[1] + 2.268 * s[2] + 1.829 * s[3];
}

TEST(InvertedPendulumTest, SpecAndModelHaveGymDimensions) {
  auto task = testing::LoadTaskOrFail("inverted_pendulum");
  ASSERT_NE(task, nullptr);
  const TaskSpec& spec = task->spec();
  EXPECT_EQ(spec.obs_dim, 4);
  EXPECT_EQ(spec.act_dim, 1);
  EXPECT_EQ(spec.model_state_dim(), 4);
  EXPECT_EQ(spec.frame_skip, 2);
  EXPECT_EQ(spec.max_episode_steps, 1000);
  EXPECT_EQ(spec.act_low, std::vector<double>{-3.0});
  EXPECT_EQ(spec.act_high, std::vector<double>{3.0});
  EXPECT_TRUE(spec.translation_indices.empty());
  const mjModel* m = task->model();
  EXPECT_EQ(m->nq, 2);
  EXPECT_EQ(m->nv, 2);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.02);
  EXPECT_DOUBLE_EQ(task->dt(), 0.04);
  EXPECT_DOUBLE_EQ(m->actuator_gear[0], 100.0);
  EXPECT_TRUE(m->actuator_ctrllimited[0]);
  EXPECT_DOUBLE_EQ(m->dof_damping[0], 1.0);
  EXPECT_DOUBLE_EQ(m->dof_damping[1], 1.0);
}

TEST(InvertedPendulumTest, FindsTaskByGymIdInAnyCase) {
  auto task = LoadedTask::Load("invertedpendulum-V2");
  ASSERT_TRUE(task.ok()) << task.status();
  EXPECT_EQ((*task)->spec().id, "inverted_pendulum");
}

TEST(InvertedPendulumTest, StepsWithoutMujocoWarningsOrErrors) {
  auto task = testing::LoadTaskOrFail("inverted_pendulum");
  ASSERT_NE(task, nullptr);
  // Wild actions, which drive the pole to fall again and again.
  const std::vector<testing::RecordedStep> steps = testing::RecordSteps(
      task, 7, 1.0, 300,
      [](int t) { return std::vector<double>{3.0 * std::sin(0.37 * t)}; });
  EXPECT_EQ(steps.size(), 300u);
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
    EXPECT_EQ(task->task().Terminated(s), sim_done);
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(s[i], d->qpos[i]);
      EXPECT_EQ(s[2 + i], d->qvel[i]);
    }
    terminated = r.terminated;
  }
  EXPECT_TRUE(terminated);
}

TEST(InvertedPendulumTest, NonFiniteStateTerminates) {
  auto task = testing::LoadTaskOrFail("inverted_pendulum");
  ASSERT_NE(task, nullptr);
  EXPECT_FALSE(task->task().Terminated(std::vector<double>{0.5, 0.1, 3, -2}));
  EXPECT_TRUE(task->task().Terminated(std::vector<double>{0, -0.21, 0, 0}));
  EXPECT_TRUE(task->task().Terminated(std::vector<double>{NAN, 0, 0, 0}));
  EXPECT_TRUE(task->task().Terminated(std::vector<double>{0, 0, INFINITY, 0}));
}

TEST(InvertedPendulumTest, BalancedEpisodeIsTruncatedAtStep1000) {
  auto task = testing::LoadTaskOrFail("inverted_pendulum");
  ASSERT_NE(task, nullptr);
  Env env(task, 11, 1.0);
  std::vector<double> s(4);
  env.Reset(s);
  int steps = 0;
  double total = 0.0;
  StepResult r;
  do {
    const double a = Balance(s);
    r = env.Step({&a, 1}, s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    ASSERT_FALSE(r.terminated) << "fell at step " << steps;
    total += r.reward;
    ++steps;
  } while (!r.truncated && steps < 2000);
  EXPECT_EQ(steps, 1000);
  EXPECT_EQ(total, 1000.0);
}

TEST(InvertedPendulumTest, ResetNoiseStaysWithinGymBounds) {
  auto task = testing::LoadTaskOrFail("inverted_pendulum");
  ASSERT_NE(task, nullptr);
  Env env(task, 5, 1.0);
  std::vector<double> s(4);
  double max_abs = 0.0;
  for (int k = 0; k < 500; ++k) {
    env.Reset(s);
    for (double v : s) {
      EXPECT_LE(std::abs(v), 0.01);
      max_abs = std::max(max_abs, std::abs(v));
    }
  }
  EXPECT_GT(max_abs, 0.009);  // The whole interval is used.
  Env quiet(task, 5, 0.0);
  quiet.Reset(s);
  EXPECT_EQ(s, std::vector<double>(4, 0.0));
}

TEST(InvertedPendulumTest, SameSeedAndActionsGiveBitIdenticalTrajectories) {
  auto task = testing::LoadTaskOrFail("inverted_pendulum");
  ASSERT_NE(task, nullptr);
  testing::ExpectBitIdenticalTrajectories(task, 42, 100, [](int t) {
    return std::vector<double>{2.5 * std::sin(0.2 * t)};
  });
  // Another seed starts elsewhere.
  Env a(task, 42, 1.0);
  Env c(task, 43, 1.0);
  std::vector<double> sa(4);
  std::vector<double> sc(4);
  a.Reset(sa);
  c.Reset(sc);
  EXPECT_NE(sa, sc);
}

}  // namespace
}  // namespace shrinkrl
