// Ant task: spec, model, reward/termination against the simulator, the
// healthy-z termination, the 1000-step limit, reset distribution,
// determinism.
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

constexpr int kStateDim = 29;

std::vector<double> Action(int t) { return testing::SineAction(t, 8, 1.3); }

bool SimHealthy(const mjModel* m, const mjData* d) {
  for (int i = 0; i < m->nq; ++i) {
    if (!std::isfinite(d->qpos[i])) return false;
  }
  for (int i = 0; i < m->nv; ++i) {
    if (!std::isfinite(d->qvel[i])) return false;
  }
  return 0.2 <= d->qpos[2] && d->qpos[2] <= 1.0;
}

TEST(AntTest, SpecAndModelHaveGymDimensions) {
  auto task = testing::LoadTaskOrFail("ant");
  ASSERT_NE(task, nullptr);
  const TaskSpec& spec = task->spec();
  EXPECT_EQ(spec.obs_dim, 27);
  EXPECT_EQ(spec.act_dim, 8);
  EXPECT_EQ(spec.model_state_dim(), kStateDim);
  EXPECT_EQ(spec.frame_skip, 5);
  EXPECT_EQ(spec.max_episode_steps, 1000);
  EXPECT_EQ(spec.translation_indices, (std::vector<int>{27, 28}));
  EXPECT_EQ(spec.act_low, std::vector<double>(8, -1.0));
  const mjModel* m = task->model();
  EXPECT_EQ(m->nq, 15);
  EXPECT_EQ(m->nv, 14);
  EXPECT_EQ(m->nbody, 14);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_DOUBLE_EQ(task->dt(), 0.05);
  EXPECT_DOUBLE_EQ(m->qpos0[2], 0.75);
  for (int i = 0; i < 8; ++i) EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], 150.0);
  EXPECT_DOUBLE_EQ(m->dof_armature[0], 0.0);
  EXPECT_DOUBLE_EQ(m->dof_armature[6], 1.0);
  EXPECT_DOUBLE_EQ(m->dof_damping[6], 1.0);
  // Gym's actuator order starts with the back right leg (hip_4).
  EXPECT_EQ(m->actuator_trnid[0], mj_name2id(m, mjOBJ_JOINT, "hip_4"));
}

TEST(AntTest, StepsWithoutMujocoWarningsOrErrors) {
  auto task = testing::LoadTaskOrFail("ant");
  ASSERT_NE(task, nullptr);
  const std::vector<testing::RecordedStep> steps =
      testing::RecordSteps(task, 7, 1.0, 400, Action);
  EXPECT_EQ(steps.size(), 400u);
}

// x_vel (torso xpos before/after, as Gym's get_body_com) + 1 - 0.5|clip a|^2
// and the healthy test, recomputed from mjData.
TEST(AntTest, RewardAndTerminationMatchSimulatorState) {
  auto task = testing::LoadTaskOrFail("ant");
  ASSERT_NE(task, nullptr);
  const mjModel* m = task->model();
  const int torso = mj_name2id(m, mjOBJ_BODY, "torso");
  Env env(task, 3, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  for (int t = 0; t < 200; ++t) {
    const double x_before = env.data()->xpos[3 * torso];
    const auto a = Action(t);
    const double ctrl =
        testing::SumOfSquares(testing::ClipToActionRange(task->spec(), a));
    StepResult r = env.Step(a, s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    const mjData* d = env.data();
    const double x_vel = (d->xpos[3 * torso] - x_before) / 0.05;
    EXPECT_NEAR(r.reward, x_vel + 1.0 - 0.5 * ctrl, 1e-9) << "step " << t;
    EXPECT_EQ(r.terminated, !SimHealthy(m, d)) << "step " << t;
    for (int i = 0; i < 13; ++i) EXPECT_EQ(s[i], d->qpos[2 + i]);
    for (int i = 0; i < 14; ++i) EXPECT_EQ(s[13 + i], d->qvel[i]);
    if (r.terminated) env.Reset(s);
  }
}

// The torso too low (fallen) or too high (jumped) is unhealthy.
TEST(AntTest, TerminatesWhenTorsoLeavesHealthyZRange) {
  auto task = testing::LoadTaskOrFail("ant");
  ASSERT_NE(task, nullptr);
  const mjModel* m = task->model();
  mjData* d = mj_makeData(m);
  std::vector<double> s(kStateDim);
  for (const auto& [z, done] :
       std::vector<std::pair<double, bool>>{{0.19, true},
                                            {0.2, false},
                                            {0.55, false},
                                            {1.0, false},
                                            {1.01, true}}) {
    mj_resetData(m, d);
    d->qpos[2] = z;
    mj_forward(m, d);
    task->task().EncodeModelState(m, d, s);
    EXPECT_EQ(task->task().Terminated(s), done) << "z = " << z;
  }
  mj_resetData(m, d);
  d->qvel[3] = NAN;
  task->task().EncodeModelState(m, d, s);
  EXPECT_TRUE(task->task().Terminated(s));
  mj_deleteData(d);
}

TEST(AntTest, RestingAntIsTruncatedAtStep1000) {
  auto task = testing::LoadTaskOrFail("ant");
  ASSERT_NE(task, nullptr);
  const std::vector<testing::RecordedStep> steps = testing::RecordSteps(
      task, 11, 1.0, 1000, [](int) { return std::vector<double>(8, 0.0); });
  ASSERT_EQ(steps.size(), 1000u);
  for (int t = 1; t <= 1000; ++t) {
    ASSERT_FALSE(steps[t - 1].result.terminated) << "step " << t;
    ASSERT_EQ(steps[t - 1].result.truncated, t == 1000) << "step " << t;
  }
}

TEST(AntTest, ResetNoiseFollowsGymDistribution) {
  auto task = testing::LoadTaskOrFail("ant");
  ASSERT_NE(task, nullptr);
  const mjModel* m = task->model();
  Env env(task, 5, 1.0);
  std::vector<double> s(kStateDim);
  double max_q = 0.0;
  double sum_v2 = 0.0;
  const int n = 500;
  for (int k = 0; k < n; ++k) {
    env.Reset(s);
    const mjData* d = env.data();
    // Position and hinges: qpos0 + U(-0.1, 0.1). The quaternion gets the
    // same noise, but MuJoCo normalises it in mj_forward (as in Gym).
    for (int i = 0; i < m->nq; ++i) {
      if (i >= 3 && i < 7) continue;
      const double dq = d->qpos[i] - m->qpos0[i];
      EXPECT_LE(std::abs(dq), 0.1);
      max_q = std::max(max_q, std::abs(dq));
    }
    EXPECT_NEAR(std::hypot(std::hypot(d->qpos[3], d->qpos[4]),
                           std::hypot(d->qpos[5], d->qpos[6])),
                1.0, 1e-12);
    for (int i = 0; i < m->nv; ++i) sum_v2 += d->qvel[i] * d->qvel[i];
  }
  EXPECT_GT(max_q, 0.099);
  EXPECT_NEAR(sum_v2 / (m->nv * n), 0.01, 0.001);  // 0.1 N(0, 1).
  testing::ExpectZeroNoiseResetIsExact(task);
}

TEST(AntTest, SameSeedAndActionsGiveBitIdenticalTrajectories) {
  auto task = testing::LoadTaskOrFail("ant");
  ASSERT_NE(task, nullptr);
  testing::ExpectBitIdenticalTrajectories(task, 42, 100, Action);
}

}  // namespace
}  // namespace shrinkrl
