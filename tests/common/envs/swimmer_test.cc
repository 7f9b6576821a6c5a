// Swimmer task: spec and model, observation layout, reward against values
// computed from mjData, no termination, the 1000-step limit, the reset
// distribution, determinism.
#include <mujoco/mujoco.h>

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

constexpr int kStateDim = 9;

std::vector<double> Action(int t) { return testing::SineAction(t, 2, 1.2); }

TEST(SwimmerTest, SpecAndModelHaveGymDimensions) {
  auto task = testing::LoadTaskOrFail("swimmer");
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
  Env env(testing::LoadTaskOrFail("swimmer"), 5, 1.0);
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
  Env env(testing::LoadTaskOrFail("swimmer"), 5, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  for (int t = 0; t < 100; ++t) {
    env.Step(Action(t), s);
    ASSERT_EQ(env.data()->ncon, 0) << "step " << t;
  }
}

TEST(SwimmerTest, RewardMatchesTheSimulatorAndNeverTerminates) {
  auto task = testing::LoadTaskOrFail("swimmer");
  const Task& swimmer = task->task();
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
  testing::ExpectUniformResetNoiseWithin(testing::LoadTaskOrFail("swimmer"),
                                         0.1, {1.0, 0.5});
}

TEST(SwimmerTest, SameSeedAndActionsGiveBitIdenticalTrajectories) {
  testing::ExpectBitIdenticalTrajectories(testing::LoadTaskOrFail("swimmer"), 9,
                                          300, Action);
}

}  // namespace
}  // namespace shrinkrl
