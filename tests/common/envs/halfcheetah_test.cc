// HalfCheetah task: spec and model, observation layout, reward against
// values computed from mjData, no termination, the 1000-step limit, the
// reset distribution, determinism.
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "common/envs/env.h"
#include "common/envs/tasks.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/task_test_util.h"

namespace shrinkrl {
namespace {

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

constexpr int kStateDim = 18;

std::vector<double> Action(int t) { return testing::SineAction(t, 6, 1.2); }

TEST(HalfCheetahTest, SpecAndModelHaveGymDimensions) {
  auto task = testing::LoadTaskOrFail("halfcheetah");
  const TaskSpec& spec = task->spec();
  EXPECT_EQ(spec.gym_id, "HalfCheetah-v3");
  EXPECT_EQ(spec.obs_dim, 17);
  EXPECT_EQ(spec.act_dim, 6);
  EXPECT_EQ(spec.model_state_dim(), kStateDim);
  EXPECT_EQ(spec.frame_skip, 5);
  EXPECT_EQ(spec.max_episode_steps, 1000);
  EXPECT_EQ(spec.translation_indices, std::vector<int>{17});
  EXPECT_EQ(spec.act_low, std::vector<double>(6, -1.0));
  EXPECT_EQ(spec.act_high, std::vector<double>(6, 1.0));
  const mjModel* m = task->model();
  EXPECT_EQ(m->nq, 9);
  EXPECT_EQ(m->nv, 9);
  EXPECT_EQ(m->nu, 6);
  EXPECT_EQ(m->opt.integrator, mjINT_EULER);
  EXPECT_DOUBLE_EQ(task->dt(), 0.05);
  double mass = 0;
  for (int b = 0; b < m->nbody; ++b) mass += m->body_mass[b];
  EXPECT_NEAR(mass, 14.0, 1e-9);  // settotalmass.
}

TEST(HalfCheetahTest, ModelStateIsQposUnclippedQvelAndRootX) {
  Env env(testing::LoadTaskOrFail("halfcheetah"), 5, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  bool beyond_ten = false;
  for (int t = 0; t < 300; ++t) {
    env.Step(Action(t), s);
    const mjData* d = env.data();
    for (int i = 0; i < 8; ++i) ASSERT_EQ(s[i], d->qpos[i + 1]);
    for (int i = 0; i < 9; ++i) {
      ASSERT_EQ(s[8 + i], d->qvel[i]);
      beyond_ten |= std::abs(d->qvel[i]) > 10.0;
    }
    ASSERT_EQ(s[17], d->qpos[0]);
  }
  EXPECT_TRUE(beyond_ten) << "velocities are not clipped: none exceeded 10";
}

TEST(HalfCheetahTest, RewardMatchesTheSimulatorAndNeverTerminates) {
  auto task = testing::LoadTaskOrFail("halfcheetah");
  const Task& cheetah = task->task();
  Env env(task, 11, 1.0);
  std::vector<double> s(kStateDim), s_next(kStateDim);
  env.Reset(s);
  for (int t = 0; t < 1000; ++t) {
    const std::vector<double> a = Action(t);
    const double x_before = env.data()->qpos[0];
    const StepResult r = env.Step(a, s_next);
    ASSERT_TRUE(r.status.ok()) << r.status;
    const std::vector<double> clipped =
        testing::ClipToActionRange(task->spec(), a);
    const double ctrl = testing::SumOfSquares(clipped);
    const double expected =
        (env.data()->qpos[0] - x_before) / 0.05 - 0.1 * ctrl;
    ASSERT_NEAR(r.reward, expected, 1e-9) << "step " << t;
    ASSERT_NEAR(cheetah.Reward(s, clipped, s_next, task->dt()), expected, 1e-9);
    ASSERT_FALSE(r.terminated);
    ASSERT_FALSE(cheetah.Terminated(s_next));
    ASSERT_EQ(r.truncated, t == 999) << "step " << t;
    s = s_next;
  }
}

TEST(HalfCheetahTest, ResetNoiseIsUniformOnQposAndNormalOnQvel) {
  auto task = testing::LoadTaskOrFail("halfcheetah");
  const mjModel* m = task->model();
  double largest = 0.0, sum = 0.0, sum_sq = 0.0;
  int n = 0;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    Env env(task, seed, 1.0);
    std::vector<double> s(kStateDim);
    env.Reset(s);
    for (int i = 0; i < m->nq; ++i) {
      const double dev = std::abs(env.data()->qpos[i] - m->qpos0[i]);
      ASSERT_LE(dev, 0.1);
      largest = std::max(largest, dev);
    }
    for (int i = 0; i < m->nv; ++i) {
      sum += env.data()->qvel[i];
      sum_sq += env.data()->qvel[i] * env.data()->qvel[i];
      ++n;
    }
  }
  EXPECT_GT(largest, 0.095);
  // qvel ~ 0.1 N(0, 1): 1800 draws give mean and std well inside these.
  const double mean = sum / n;
  const double stddev = std::sqrt(sum_sq / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.01);
  EXPECT_NEAR(stddev, 0.1, 0.01);
}

TEST(HalfCheetahTest, SameSeedAndActionsGiveBitIdenticalTrajectories) {
  testing::ExpectBitIdenticalTrajectories(
      testing::LoadTaskOrFail("halfcheetah"), 9, 300, Action);
}

}  // namespace
}  // namespace shrinkrl
