// Humanoid task: reward and termination against Gym v3's formulas evaluated
// on mjData (cfrc_ext via mj_rnePostConstraint), the fall, and real contact
// forces in the observation. What every task states (spec, model, model
// state, time limit, reset, determinism) is in task_table_test.cc.
#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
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

constexpr int kStateDim = 378;
constexpr int kCfrcExt = 292;

std::vector<double> Action(int t) { return testing::SineAction(t, 17, 0.5); }

double ComX(const mjModel* m, const mjData* d) {
  double mass = 0.0;
  double x = 0.0;
  for (int b = 0; b < m->nbody; ++b) {
    mass += m->body_mass[b];
    x += m->body_mass[b] * d->xipos[3 * b];
  }
  return x / mass;
}

// TaskTableTest.ModelStateIsTheDeclaredLayoutOfMjData checks the
// observation's cfrc_ext against mj_rnePostConstraint on this trajectory;
// here, that the feet and body touch the floor with real forces on it.
TEST(HumanoidTest, ObservedContactForcesAreRealOnTheLayoutTrajectory) {
  auto task = testing::LoadTaskOrFail("humanoid");
  ASSERT_NE(task, nullptr);
  Env env(task, 5, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  int with_contacts = 0;
  for (int t = 0; t < 200; ++t) {
    StepResult r = env.Step(Action(t), s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    double norm = 0.0;
    for (int i = kCfrcExt; i < kCfrcExt + 84; ++i) norm += s[i] * s[i];
    if (env.data()->ncon > 0 && norm > 1.0) ++with_contacts;
    if (r.terminated || r.truncated) env.Reset(s);
  }
  EXPECT_GT(with_contacts, 20);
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
    for (double f : testing::ReferenceCfrcExt(m, d)) contact += f * f;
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

}  // namespace
}  // namespace shrinkrl
