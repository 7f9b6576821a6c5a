// Pusher task: spec, model, reward from the state before the step against
// the simulator, the 100-step limit, reset distribution, determinism.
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

constexpr int kStateDim = 23;

// Exceeds the +-2 range at times, to exercise clipping.
std::vector<double> Action(int t) { return testing::SineAction(t, 7, 2.5); }

double Dist(const double* p, const double* q) {
  return std::sqrt((p[0] - q[0]) * (p[0] - q[0]) +
                   (p[1] - q[1]) * (p[1] - q[1]) +
                   (p[2] - q[2]) * (p[2] - q[2]));
}

TEST(PusherTest, SpecAndModelHaveGymDimensions) {
  auto task = testing::LoadTaskOrFail("pusher");
  ASSERT_NE(task, nullptr);
  const TaskSpec& spec = task->spec();
  EXPECT_EQ(spec.obs_dim, 23);
  EXPECT_EQ(spec.act_dim, 7);
  EXPECT_EQ(spec.model_state_dim(), kStateDim);
  EXPECT_EQ(spec.frame_skip, 5);
  EXPECT_EQ(spec.max_episode_steps, 100);
  EXPECT_EQ(spec.act_low, std::vector<double>(7, -2.0));
  EXPECT_EQ(spec.act_high, std::vector<double>(7, 2.0));
  const mjModel* m = task->model();
  EXPECT_EQ(m->nq, 11);
  EXPECT_EQ(m->nv, 11);
  EXPECT_EQ(m->opt.integrator, mjINT_EULER);
  EXPECT_EQ(m->opt.iterations, 20);
  EXPECT_DOUBLE_EQ(m->opt.gravity[2], 0.0);
  EXPECT_DOUBLE_EQ(task->dt(), 0.05);
  EXPECT_DOUBLE_EQ(m->dof_armature[0], 0.04);
  EXPECT_DOUBLE_EQ(m->dof_damping[2], 0.1);
  EXPECT_DOUBLE_EQ(m->dof_damping[7], 0.5);
  EXPECT_EQ(mj_name2id(m, mjOBJ_JOINT, "obj_slidey"), 7);
}

TEST(PusherTest, StepsWithoutMujocoWarningsOrErrors) {
  auto task = testing::LoadTaskOrFail("pusher");
  ASSERT_NE(task, nullptr);
  const std::vector<testing::RecordedStep> steps =
      testing::RecordSteps(task, 7, 1.0, 300, Action);
  EXPECT_EQ(steps.size(), 300u);
  for (const testing::RecordedStep& step : steps) {
    EXPECT_FALSE(step.result.terminated);
  }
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
    const mjData* after = env.data();
    for (int i = 0; i < 7; ++i) {
      EXPECT_EQ(s[i], after->qpos[i]);
      EXPECT_EQ(s[7 + i], after->qvel[i]);
    }
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(s[14 + k], after->xpos[3 * tip + k]);
      EXPECT_EQ(s[17 + k], after->xpos[3 * obj + k]);
      EXPECT_EQ(s[20 + k], after->xpos[3 * goal + k]);
    }
  }
}

TEST(PusherTest, NeverTerminatesAndTruncatesAtStep100) {
  auto task = testing::LoadTaskOrFail("pusher");
  ASSERT_NE(task, nullptr);
  const std::vector<testing::RecordedStep> steps = testing::RecordSteps(
      task, 9, 1.0, 100, [](int t) { return Action(t + 1); });
  ASSERT_EQ(steps.size(), 100u);
  for (int t = 1; t <= 100; ++t) {
    EXPECT_FALSE(steps[t - 1].result.terminated);
    EXPECT_EQ(steps[t - 1].result.truncated, t == 100) << "step " << t;
  }
}

// Arm at qpos0 with qvel U(+-0.005); object (obj_slidey, obj_slidex) =
// (U(-0.3, 0), U(-0.2, 0.2)) at least 0.17 from the origin; goal at rest at
// its body position.
TEST(PusherTest, ResetFollowsGymDistribution) {
  auto task = testing::LoadTaskOrFail("pusher");
  ASSERT_NE(task, nullptr);
  Env env(task, 5, 1.0);
  std::vector<double> s(kStateDim);
  double max_v = 0.0;
  for (int k = 0; k < 500; ++k) {
    env.Reset(s);
    const mjData* d = env.data();
    for (int i = 0; i < 7; ++i) {
      EXPECT_EQ(d->qpos[i], 0.0);
      EXPECT_LE(std::abs(d->qvel[i]), 0.005);
      max_v = std::max(max_v, std::abs(d->qvel[i]));
    }
    EXPECT_GE(d->qpos[7], -0.3);
    EXPECT_LE(d->qpos[7], 0.0);
    EXPECT_LE(std::abs(d->qpos[8]), 0.2);
    EXPECT_GT(std::hypot(d->qpos[7], d->qpos[8]), 0.17);
    for (int i = 7; i < 11; ++i) EXPECT_EQ(d->qvel[i], 0.0);
    EXPECT_EQ(d->qpos[9], 0.0);
    EXPECT_EQ(d->qpos[10], 0.0);
    EXPECT_NEAR(s[20], 0.45, 1e-12);
    EXPECT_NEAR(s[21], -0.05, 1e-12);
    EXPECT_NEAR(s[22], -0.323, 1e-12);
  }
  EXPECT_GT(max_v, 0.0049);
}

// Noise 0: the arm at rest; the object placement is still drawn.
TEST(PusherTest, ZeroNoiseStopsArmButStillPlacesObject) {
  auto task = testing::LoadTaskOrFail("pusher");
  ASSERT_NE(task, nullptr);
  Env a(task, 1, 0.0);
  Env b(task, 2, 0.0);
  std::vector<double> sa(kStateDim);
  std::vector<double> sb(kStateDim);
  a.Reset(sa);
  b.Reset(sb);
  for (int i = 0; i < 11; ++i) {
    EXPECT_EQ(a.data()->qvel[i], 0.0);
    EXPECT_EQ(b.data()->qvel[i], 0.0);
  }
  EXPECT_NE(a.data()->qpos[7], b.data()->qpos[7]);
}

TEST(PusherTest, SameSeedAndActionsGiveBitIdenticalTrajectories) {
  auto task = testing::LoadTaskOrFail("pusher");
  ASSERT_NE(task, nullptr);
  testing::ExpectBitIdenticalTrajectories(task, 42, 150, Action);
}

}  // namespace
}  // namespace shrinkrl
