// Humanoid task: spec, model, the 376-entry observation (cfrc_ext checked
// against mj_rnePostConstraint), reward/termination against the simulator,
// reset distribution, determinism.
#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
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

constexpr int kObsDim = 376;
constexpr int kStateDim = 378;
constexpr int kCfrcExt = 292;

std::vector<double> Action(int t) { return testing::SineAction(t, 17, 0.5); }

// cfrc_ext as MuJoCo itself computes it, on a copy of the simulator state.
std::vector<double> ReferenceCfrcExt(const mjModel* m, const mjData* d) {
  mjData* copy = mj_makeData(m);
  mj_copyData(copy, m, d);
  mj_rnePostConstraint(m, copy);
  std::vector<double> out(copy->cfrc_ext, copy->cfrc_ext + 6 * m->nbody);
  mj_deleteData(copy);
  return out;
}

double ComX(const mjModel* m, const mjData* d) {
  double mass = 0.0;
  double x = 0.0;
  for (int b = 0; b < m->nbody; ++b) {
    mass += m->body_mass[b];
    x += m->body_mass[b] * d->xipos[3 * b];
  }
  return x / mass;
}

TEST(HumanoidTest, SpecAndModelHaveGymDimensions) {
  auto task = testing::LoadTaskOrFail("humanoid");
  ASSERT_NE(task, nullptr);
  const TaskSpec& spec = task->spec();
  EXPECT_EQ(spec.obs_dim, kObsDim);
  EXPECT_EQ(spec.act_dim, 17);
  EXPECT_EQ(spec.model_state_dim(), kStateDim);
  EXPECT_EQ(spec.frame_skip, 5);
  EXPECT_EQ(spec.max_episode_steps, 1000);
  EXPECT_EQ(spec.translation_indices, (std::vector<int>{376, 377}));
  EXPECT_EQ(spec.act_low, std::vector<double>(17, -0.4));
  EXPECT_EQ(spec.act_high, std::vector<double>(17, 0.4));
  const mjModel* m = task->model();
  EXPECT_EQ(m->nq, 24);
  EXPECT_EQ(m->nv, 23);
  EXPECT_EQ(m->nbody, 14);
  EXPECT_EQ(m->ntendon, 2);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_EQ(m->opt.solver, mjSOL_PGS);
  EXPECT_EQ(m->opt.iterations, 50);
  EXPECT_DOUBLE_EQ(task->dt(), 0.015);
  EXPECT_DOUBLE_EQ(m->qpos0[2], 1.4);
  const int hip_y = mj_name2id(m, mjOBJ_ACTUATOR, "right_hip_y");
  EXPECT_DOUBLE_EQ(m->actuator_gear[6 * hip_y], 300.0);
}

TEST(HumanoidTest, StepsWithoutMujocoWarningsOrErrors) {
  auto task = testing::LoadTaskOrFail("humanoid");
  ASSERT_NE(task, nullptr);
  const std::vector<testing::RecordedStep> steps =
      testing::RecordSteps(task, 7, 1.0, 300, Action);
  EXPECT_EQ(steps.size(), 300u);
}

// The observation's cfrc_ext (computed by the task from the contacts) is
// what mj_rnePostConstraint gives, while the feet and body touch the floor.
TEST(HumanoidTest, ObservationMatchesSimulatorIncludingContactForces) {
  auto task = testing::LoadTaskOrFail("humanoid");
  ASSERT_NE(task, nullptr);
  const mjModel* m = task->model();
  Env env(task, 3, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  int with_contacts = 0;
  for (int t = 0; t < 80; ++t) {
    StepResult r = env.Step(Action(t), s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    const mjData* d = env.data();
    for (int i = 0; i < 22; ++i) ASSERT_EQ(s[i], d->qpos[2 + i]);
    for (int i = 0; i < 23; ++i) ASSERT_EQ(s[22 + i], d->qvel[i]);
    for (int i = 0; i < 140; ++i) ASSERT_EQ(s[45 + i], d->cinert[i]);
    for (int i = 0; i < 84; ++i) ASSERT_EQ(s[185 + i], d->cvel[i]);
    for (int i = 0; i < 23; ++i) ASSERT_EQ(s[269 + i], d->qfrc_actuator[i]);
    const std::vector<double> ref = ReferenceCfrcExt(m, d);
    double norm = 0.0;
    for (int i = 0; i < 84; ++i) {
      EXPECT_NEAR(s[kCfrcExt + i], ref[i], 1e-9 * (1 + std::abs(ref[i])))
          << "step " << t << " entry " << i;
      norm += ref[i] * ref[i];
    }
    if (d->ncon > 0 && norm > 1.0) ++with_contacts;
    if (r.terminated) env.Reset(s);
  }
  EXPECT_GT(with_contacts, 20);  // The comparison saw real contact forces.
}

// 1.25 com_x_vel + 5 - 0.1|ctrl|^2 - min(5e-7|cfrc_ext|^2, 10) and
// 1 < z < 2, recomputed from mjData (cfrc_ext via mj_rnePostConstraint).
TEST(HumanoidTest, RewardAndTerminationMatchSimulatorState) {
  auto task = testing::LoadTaskOrFail("humanoid");
  ASSERT_NE(task, nullptr);
  const mjModel* m = task->model();
  Env env(task, 5, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  int terminations = 0;
  for (int t = 0; t < 300; ++t) {
    const double x_before = ComX(m, env.data());
    StepResult r = env.Step(Action(t), s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    const mjData* d = env.data();
    double ctrl = 0.0;
    for (int i = 0; i < m->nu; ++i) ctrl += d->ctrl[i] * d->ctrl[i];
    double contact = 0.0;
    for (double f : ReferenceCfrcExt(m, d)) contact += f * f;
    const double expected = 1.25 * (ComX(m, d) - x_before) / 0.015 + 5.0 -
                            0.1 * ctrl - std::min(5e-7 * contact, 10.0);
    EXPECT_NEAR(r.reward, expected, 1e-9) << "step " << t;
    EXPECT_EQ(r.terminated, !(1.0 < d->qpos[2] && d->qpos[2] < 2.0))
        << "step " << t;
    if (r.terminated) {
      ++terminations;
      env.Reset(s);
    }
  }
  EXPECT_GE(terminations, 1);
}

// Without control the humanoid collapses: the episode ends at the first
// step whose torso z is at most 1.
TEST(HumanoidTest, FallingHumanoidTerminatesWhenTorsoDropsToHeightOne) {
  auto task = testing::LoadTaskOrFail("humanoid");
  ASSERT_NE(task, nullptr);
  Env env(task, 11, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  const std::array<double, 17> zero{};
  int t = 0;
  for (; t < 1000; ++t) {
    StepResult r = env.Step(zero, s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    if (r.terminated) break;
    ASSERT_GT(env.data()->qpos[2], 1.0);
  }
  EXPECT_LT(t, 1000);
  EXPECT_LE(env.data()->qpos[2], 1.0);
  std::vector<double> high(kStateDim, 0.0);
  high[0] = 2.0;
  EXPECT_TRUE(task->task().Terminated(high));
  high[0] = 1.9;
  EXPECT_FALSE(task->task().Terminated(high));
}

TEST(HumanoidTest, ResetNoiseStaysWithinGymBounds) {
  auto task = testing::LoadTaskOrFail("humanoid");
  ASSERT_NE(task, nullptr);
  const mjModel* m = task->model();
  Env env(task, 5, 1.0);
  std::vector<double> s(kStateDim);
  double max_v = 0.0;
  for (int k = 0; k < 300; ++k) {
    env.Reset(s);
    const mjData* d = env.data();
    for (int i = 0; i < m->nq; ++i) {
      if (i >= 3 && i < 7) continue;  // Quaternion: normalised by MuJoCo.
      EXPECT_LE(std::abs(d->qpos[i] - m->qpos0[i]), 0.01);
    }
    for (int i = 0; i < m->nv; ++i) {
      EXPECT_LE(std::abs(d->qvel[i]), 0.01);
      max_v = std::max(max_v, std::abs(d->qvel[i]));
    }
  }
  EXPECT_GT(max_v, 0.0099);
  testing::ExpectZeroNoiseResetIsExact(task);
}

TEST(HumanoidTest, SameSeedAndActionsGiveBitIdenticalTrajectories) {
  auto task = testing::LoadTaskOrFail("humanoid");
  ASSERT_NE(task, nullptr);
  testing::ExpectBitIdenticalTrajectories(task, 42, 60, Action);
}

}  // namespace
}  // namespace shrinkrl
