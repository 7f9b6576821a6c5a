// Swimmer task: spec and model, observation layout, reward against values
// computed from mjData, no termination, the 1000-step limit, the reset
// distribution, determinism.
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "common/envs/env.h"
#include "common/envs/tasks.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"

namespace shrinkrl {
namespace {

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

constexpr int kStateDim = 9;

std::shared_ptr<const LoadedTask> LoadSwimmer() {
  auto loaded = LoadedTask::Load("swimmer");
  EXPECT_TRUE(loaded.ok()) << loaded.status();
  return loaded.ok() ? *loaded : nullptr;
}

std::vector<double> Action(int t) {
  std::vector<double> a(2);
  for (int j = 0; j < 2; ++j) a[j] = 1.2 * std::sin(0.3 * t * (j + 1) + j);
  return a;
}

TEST(SwimmerTest, SpecAndModelHaveGymDimensions) {
  auto task = LoadSwimmer();
  const TaskSpec& spec = task->spec();
  EXPECT_EQ(spec.gym_id, "Swimmer-v3");
  EXPECT_EQ(spec.obs_dim, 8);
  EXPECT_EQ(spec.act_dim, 2);
  EXPECT_EQ(spec.model_state_dim(), kStateDim);
  EXPECT_EQ(spec.frame_skip, 4);
  EXPECT_EQ(spec.max_episode_steps, 1000);
  EXPECT_EQ(spec.translation_indices, std::vector<int>{8});
  EXPECT_EQ(spec.act_low, std::vector<double>(2, -1.0));
  EXPECT_EQ(spec.act_high, std::vector<double>(2, 1.0));
  const mjModel* m = task->model();
  EXPECT_EQ(m->nq, 5);
  EXPECT_EQ(m->nv, 5);
  EXPECT_EQ(m->nu, 2);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_EQ(m->opt.viscosity, 0.1);
  EXPECT_EQ(m->opt.density, 4000.0);
  EXPECT_DOUBLE_EQ(task->dt(), 0.04);
}

TEST(SwimmerTest, ModelStateIsQposWithoutXyQvelAndX) {
  Env env(LoadSwimmer(), 5, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  for (int t = 0; t < 200; ++t) {
    env.Step(Action(t), s);
    const mjData* d = env.data();
    for (int i = 0; i < 3; ++i) ASSERT_EQ(s[i], d->qpos[i + 2]);
    for (int i = 0; i < 5; ++i) ASSERT_EQ(s[3 + i], d->qvel[i]);
    ASSERT_EQ(s[8], d->qpos[0]);
  }
}

TEST(SwimmerTest, SwimsWithoutContacts) {
  Env env(LoadSwimmer(), 5, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  for (int t = 0; t < 100; ++t) {
    env.Step(Action(t), s);
    ASSERT_EQ(env.data()->ncon, 0) << "step " << t;
  }
}

TEST(SwimmerTest, RewardMatchesTheSimulatorAndNeverTerminates) {
  auto task = LoadSwimmer();
  const Task& swimmer = task->task();
  Env env(task, 11, 1.0);
  std::vector<double> s(kStateDim), s_next(kStateDim);
  env.Reset(s);
  for (int t = 0; t < 1000; ++t) {
    const std::vector<double> a = Action(t);
    const double x_before = env.data()->qpos[0];
    const StepResult r = env.Step(a, s_next);
    ASSERT_TRUE(r.status.ok()) << r.status;
    std::vector<double> clipped(2);
    double ctrl = 0;
    for (int j = 0; j < 2; ++j) {
      clipped[j] = std::clamp(a[j], -1.0, 1.0);
      ctrl += clipped[j] * clipped[j];
    }
    const double expected =
        (env.data()->qpos[0] - x_before) / 0.04 - 1e-4 * ctrl;
    ASSERT_NEAR(r.reward, expected, 1e-9) << "step " << t;
    ASSERT_NEAR(swimmer.Reward(s, clipped, s_next, task->dt()), expected, 1e-9);
    ASSERT_FALSE(r.terminated);
    ASSERT_FALSE(swimmer.Terminated(s_next));
    ASSERT_EQ(r.truncated, t == 999) << "step " << t;
    s = s_next;
  }
}

TEST(SwimmerTest, ResetNoiseIsUniformWithinItsBounds) {
  auto task = LoadSwimmer();
  const mjModel* m = task->model();
  for (double scale : {1.0, 0.5}) {
    const double bound = 0.1 * scale;
    double largest = 0.0;
    for (uint64_t seed = 0; seed < 100; ++seed) {
      Env env(task, seed, scale);
      std::vector<double> s(kStateDim);
      env.Reset(s);
      for (int i = 0; i < m->nq; ++i) {
        const double dev = std::abs(env.data()->qpos[i] - m->qpos0[i]);
        ASSERT_LE(dev, bound);
        largest = std::max(largest, dev);
      }
      for (int i = 0; i < m->nv; ++i) {
        ASSERT_LE(std::abs(env.data()->qvel[i]), bound);
      }
    }
    EXPECT_GT(largest, 0.95 * bound) << "noise scale not applied";
  }
}

TEST(SwimmerTest, SameSeedAndActionsGiveBitIdenticalTrajectories) {
  auto task = LoadSwimmer();
  Env a(task, 9, 1.0), b(task, 9, 1.0);
  std::vector<double> sa(kStateDim), sb(kStateDim);
  a.Reset(sa);
  b.Reset(sb);
  for (int t = 0; t < 300; ++t) {
    const StepResult ra = a.Step(Action(t), sa);
    const StepResult rb = b.Step(Action(t), sb);
    ASSERT_EQ(sa, sb) << "step " << t;
    ASSERT_EQ(ra.reward, rb.reward);
  }
}

}  // namespace
}  // namespace shrinkrl
