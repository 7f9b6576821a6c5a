// Reacher task: the reward from the state before the step against Gym's
// formula evaluated on mjData, and the goal placement. What every task
// states (spec, model, model state, no termination, time limit, reset
// noise, determinism) is in task_table_test.cc.
#include <mujoco/mujoco.h>

#include <algorithm>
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

constexpr int kStateDim = 11;

// Deliberately exceeds the action range at times, to exercise clipping.
std::vector<double> Action(int t) {
  return {1.4 * std::sin(0.3 * t), 1.2 * std::cos(0.45 * t + 1)};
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
  }
}

// The goal (qpos[2:4]) is uniform on the disc of radius 0.2, at rest, with
// the target body on it.
TEST(ReacherTest, ResetPlacesGoalInTheDiscWithTheTargetOnIt) {
  auto task = testing::LoadTaskOrFail("reacher");
  ASSERT_NE(task, nullptr);
  const int target = mj_name2id(task->model(), mjOBJ_BODY, "target");
  Env env(task, 5, 1.0);
  std::vector<double> s(kStateDim);
  double max_goal = 0.0;
  for (int k = 0; k < 500; ++k) {
    env.Reset(s);
    const mjData* d = env.data();
    EXPECT_LT(std::hypot(d->qpos[2], d->qpos[3]), 0.2);
    max_goal = std::max(max_goal, std::hypot(d->qpos[2], d->qpos[3]));
    EXPECT_NEAR(d->xpos[3 * target], d->qpos[2], 1e-12);
    EXPECT_NEAR(d->xpos[3 * target + 1], d->qpos[3], 1e-12);
  }
  EXPECT_GT(max_goal, 0.19);
}

// Noise 0 puts the arm exactly at qpos0, at rest (TaskTableTest); the goal
// is still drawn.
TEST(ReacherTest, ZeroNoiseResetStillDrawsGoal) {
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
    EXPECT_LT(std::hypot(d->qpos[2], d->qpos[3]), 0.2);
  }
  EXPECT_NE(a.data()->qpos[2], b.data()->qpos[2]);
}

}  // namespace
}  // namespace shrinkrl
