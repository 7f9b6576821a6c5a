// Pusher task: the reward from the state before the step against Gym's
// formula evaluated on mjData, and the object and goal placement. What every
// task states (spec, model, model state, no termination, time limit, reset
// noise, determinism) is in task_table_test.cc.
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

constexpr int kStateDim = 23;

// Exceeds the +-2 range at times, to exercise clipping.
std::vector<double> Action(int t) { return testing::SineAction(t, 7, 2.5); }

double Dist(const double* p, const double* q) {
  return std::sqrt((p[0] - q[0]) * (p[0] - q[0]) +
                   (p[1] - q[1]) * (p[1] - q[1]) +
                   (p[2] - q[2]) * (p[2] - q[2]));
}

// -|obj - goal| - 0.1|clip a|^2 - 0.5|obj - tip| with body positions read
// from mjData BEFORE the step, as Gym computes it.
TEST(PusherTest, RewardUsesSimulatorStateBeforeTheStep) {
  auto task = testing::LoadTaskOrFail("pusher");
  ASSERT_NE(task, nullptr);
  const mjModel* m = task->model();
  const int tip = mj_name2id(m, mjOBJ_BODY, "tips_arm");
  const int obj = mj_name2id(m, mjOBJ_BODY, "object");
  const int goal = mj_name2id(m, mjOBJ_BODY, "goal");
  Env env(task, 3, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  for (int t = 0; t < 100; ++t) {
    const mjData* d = env.data();
    const double near = Dist(d->xpos + 3 * obj, d->xpos + 3 * tip);
    const double dist = Dist(d->xpos + 3 * obj, d->xpos + 3 * goal);
    const auto a = Action(t);
    const double ctrl =
        testing::SumOfSquares(testing::ClipToActionRange(task->spec(), a));
    StepResult r = env.Step(a, s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    EXPECT_NEAR(r.reward, -dist - 0.1 * ctrl - 0.5 * near, 1e-9)
        << "step " << t;
  }
}

// The object (obj_slidey, obj_slidex) = (U(-0.3, 0), U(-0.2, 0.2)) at least
// 0.17 from the origin; the goal at its body position.
TEST(PusherTest, ResetPlacesObjectInItsBoxAndGoalAtItsBody) {
  auto task = testing::LoadTaskOrFail("pusher");
  ASSERT_NE(task, nullptr);
  Env env(task, 5, 1.0);
  std::vector<double> s(kStateDim);
  for (int k = 0; k < 500; ++k) {
    env.Reset(s);
    const mjData* d = env.data();
    EXPECT_GE(d->qpos[7], -0.3);
    EXPECT_LE(d->qpos[7], 0.0);
    EXPECT_LE(std::abs(d->qpos[8]), 0.2);
    EXPECT_GT(std::hypot(d->qpos[7], d->qpos[8]), 0.17);
    EXPECT_NEAR(s[20], 0.45, 1e-12);
    EXPECT_NEAR(s[21], -0.05, 1e-12);
    EXPECT_NEAR(s[22], -0.323, 1e-12);
  }
}

// Noise 0 leaves the arm at rest (TaskTableTest); the object placement is
// still drawn.
TEST(PusherTest, ZeroNoiseResetStillPlacesObject) {
  auto task = testing::LoadTaskOrFail("pusher");
  ASSERT_NE(task, nullptr);
  Env a(task, 1, 0.0);
  Env b(task, 2, 0.0);
  std::vector<double> sa(kStateDim);
  std::vector<double> sb(kStateDim);
  a.Reset(sa);
  b.Reset(sb);
  EXPECT_NE(a.data()->qpos[7], b.data()->qpos[7]);
}

}  // namespace
}  // namespace shrinkrl
