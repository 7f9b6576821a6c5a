// Reacher task: spec, model, reward from the state before the step against
// the simulator, the 50-step limit, reset distribution, determinism.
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

constexpr int kStateDim = 11;

// Deliberately exceeds the action range at times, to exercise clipping.
std::vector<double> Action(int t) {
  return {1.4 * std::sin(0.3 * t), 1.2 * std::cos(0.45 * t + 1)};
}

TEST(ReacherTest, SpecAndModelHaveGymDimensions) {
  auto task = testing::LoadTaskOrFail("reacher");
  ASSERT_NE(task, nullptr);
  const TaskSpec& spec = task->spec();
  EXPECT_EQ(spec.obs_dim, 11);
  EXPECT_EQ(spec.act_dim, 2);
  EXPECT_EQ(spec.model_state_dim(), kStateDim);
  EXPECT_EQ(spec.frame_skip, 2);
  EXPECT_EQ(spec.max_episode_steps, 50);
  EXPECT_EQ(spec.act_low, (std::vector<double>{-1.0, -1.0}));
  EXPECT_EQ(spec.act_high, (std::vector<double>{1.0, 1.0}));
  const mjModel* m = task->model();
  EXPECT_EQ(m->nq, 4);
  EXPECT_EQ(m->nv, 4);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_DOUBLE_EQ(task->dt(), 0.02);
  EXPECT_DOUBLE_EQ(m->actuator_gear[0], 200.0);
  EXPECT_DOUBLE_EQ(m->dof_armature[0], 1.0);
  EXPECT_DOUBLE_EQ(m->dof_damping[1], 1.0);
  EXPECT_DOUBLE_EQ(m->dof_armature[2], 0.0);
  EXPECT_FALSE(m->jnt_limited[0]);
  EXPECT_TRUE(m->jnt_limited[1]);
}

TEST(ReacherTest, StepsWithoutMujocoWarningsOrErrors) {
  auto task = testing::LoadTaskOrFail("reacher");
  ASSERT_NE(task, nullptr);
  const std::vector<testing::RecordedStep> steps =
      testing::RecordSteps(task, 7, 1.0, 300, Action);
  EXPECT_EQ(steps.size(), 300u);
  for (const testing::RecordedStep& step : steps) {
    EXPECT_FALSE(step.result.terminated);
  }
}

// -|fingertip - target| - |clip(a)|^2 with the distance read from mjData
// BEFORE the step, as Gym computes it.
TEST(ReacherTest, RewardUsesSimulatorStateBeforeTheStep) {
  auto task = testing::LoadTaskOrFail("reacher");
  ASSERT_NE(task, nullptr);
  const mjModel* m = task->model();
  const int tip = mj_name2id(m, mjOBJ_BODY, "fingertip");
  const int target = mj_name2id(m, mjOBJ_BODY, "target");
  Env env(task, 3, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  for (int t = 0; t < 50; ++t) {
    const mjData* d = env.data();
    double dist2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double dk = d->xpos[3 * tip + k] - d->xpos[3 * target + k];
      dist2 += dk * dk;
      EXPECT_NEAR(s[8 + k], dk, 1e-15);
    }
    const auto a = Action(t);
    const std::vector<double> clipped =
        testing::ClipToActionRange(task->spec(), a);
    const double ctrl = testing::SumOfSquares(clipped);
    const std::vector<double> before = s;
    StepResult r = env.Step(a, s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    EXPECT_NEAR(r.reward, -std::sqrt(dist2) - ctrl, 1e-9) << "step " << t;
    // r(s, a, s') ignores s'.
    EXPECT_EQ(task->task().Reward(before, clipped,
                                  std::vector<double>(kStateDim, 9.0), 0.02),
              r.reward);
    // Observation layout.
    const mjData* after = env.data();
    EXPECT_EQ(s[0], std::cos(after->qpos[0]));
    EXPECT_EQ(s[3], std::sin(after->qpos[1]));
    EXPECT_EQ(s[4], after->qpos[2]);
    EXPECT_EQ(s[7], after->qvel[1]);
  }
}

TEST(ReacherTest, NeverTerminatesAndTruncatesAtStep50) {
  auto task = testing::LoadTaskOrFail("reacher");
  ASSERT_NE(task, nullptr);
  const std::vector<testing::RecordedStep> steps = testing::RecordSteps(
      task, 9, 1.0, 50, [](int t) { return Action(t + 1); });
  ASSERT_EQ(steps.size(), 50u);
  for (int t = 1; t <= 50; ++t) {
    EXPECT_FALSE(steps[t - 1].result.terminated);
    EXPECT_EQ(steps[t - 1].result.truncated, t == 50) << "step " << t;
  }
}

TEST(ReacherTest, ResetKeepsArmNoiseInBoundsAndGoalInDisc) {
  auto task = testing::LoadTaskOrFail("reacher");
  ASSERT_NE(task, nullptr);
  Env env(task, 5, 1.0);
  std::vector<double> s(kStateDim);
  double max_goal = 0.0;
  for (int k = 0; k < 500; ++k) {
    env.Reset(s);
    const mjData* d = env.data();
    EXPECT_LE(std::abs(d->qpos[0]), 0.1);
    EXPECT_LE(std::abs(d->qpos[1]), 0.1);
    EXPECT_LT(std::hypot(d->qpos[2], d->qpos[3]), 0.2);
    max_goal = std::max(max_goal, std::hypot(d->qpos[2], d->qpos[3]));
    EXPECT_LE(std::abs(d->qvel[0]), 0.005);
    EXPECT_LE(std::abs(d->qvel[1]), 0.005);
    EXPECT_EQ(d->qvel[2], 0.0);
    EXPECT_EQ(d->qvel[3], 0.0);
    // The target body sits at the goal.
    const int target = mj_name2id(task->model(), mjOBJ_BODY, "target");
    EXPECT_NEAR(d->xpos[3 * target], d->qpos[2], 1e-12);
    EXPECT_NEAR(d->xpos[3 * target + 1], d->qpos[3], 1e-12);
  }
  EXPECT_GT(max_goal, 0.19);
}

// Noise 0 puts the arm exactly at qpos0, at rest; the goal is still drawn.
TEST(ReacherTest, ZeroNoiseResetsArmExactlyButStillDrawsGoal) {
  auto task = testing::LoadTaskOrFail("reacher");
  ASSERT_NE(task, nullptr);
  Env a(task, 1, 0.0);
  Env b(task, 2, 0.0);
  std::vector<double> sa(kStateDim);
  std::vector<double> sb(kStateDim);
  a.Reset(sa);
  b.Reset(sb);
  for (const Env* env : {&a, &b}) {
    const mjData* d = env->data();
    EXPECT_EQ(d->qpos[0], 0.0);
    EXPECT_EQ(d->qpos[1], 0.0);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(d->qvel[i], 0.0);
    EXPECT_LT(std::hypot(d->qpos[2], d->qpos[3]), 0.2);
  }
  EXPECT_NE(a.data()->qpos[2], b.data()->qpos[2]);
}

TEST(ReacherTest, SameSeedAndActionsGiveBitIdenticalTrajectories) {
  auto task = testing::LoadTaskOrFail("reacher");
  ASSERT_NE(task, nullptr);
  testing::ExpectBitIdenticalTrajectories(task, 42, 120, Action);
}

}  // namespace
}  // namespace shrinkrl
