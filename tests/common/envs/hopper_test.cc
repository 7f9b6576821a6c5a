// Hopper task: spec and model, observation layout, reward and termination
// against values computed from mjData, the 1000-step limit, the reset
// distribution, determinism.
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <limits>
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

std::vector<double> Action(int t) { return testing::SineAction(t, 3, 1.2); }

// Gym v3's is_healthy, from the simulator state.
bool SimHealthy(const mjData* d) {
  for (int i = 2; i < 6; ++i) {
    if (!(d->qpos[i] > -100 && d->qpos[i] < 100)) return false;
  }
  for (int i = 0; i < 6; ++i) {
    if (!(d->qvel[i] > -100 && d->qvel[i] < 100)) return false;
  }
  return d->qpos[1] > 0.7 && d->qpos[2] > -0.2 && d->qpos[2] < 0.2;
}

TEST(HopperTest, SpecAndModelHaveGymDimensions) {
  auto task = testing::LoadTaskOrFail("hopper");
  const TaskSpec& spec = task->spec();
  EXPECT_EQ(spec.gym_id, "Hopper-v3");
  EXPECT_EQ(spec.obs_dim, 11);
  EXPECT_EQ(spec.act_dim, 3);
  EXPECT_EQ(spec.model_state_dim(), kStateDim);
  EXPECT_EQ(spec.frame_skip, 4);
  EXPECT_EQ(spec.max_episode_steps, 1000);
  EXPECT_EQ(spec.translation_indices, std::vector<int>{11});
  EXPECT_EQ(spec.act_low, std::vector<double>(3, -1.0));
  EXPECT_EQ(spec.act_high, std::vector<double>(3, 1.0));
  const mjModel* m = task->model();
  EXPECT_EQ(m->nq, 6);
  EXPECT_EQ(m->nv, 6);
  EXPECT_EQ(m->nu, 3);
  EXPECT_EQ(m->opt.timestep, 0.002);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_DOUBLE_EQ(task->dt(), 0.008);
  EXPECT_EQ(m->qpos0[1], 1.25);  // rootz ref: z starts at the torso height.
}

void ExpectStateMatchesData(const std::vector<double>& s, const mjData* d) {
  for (int i = 0; i < 5; ++i) ASSERT_EQ(s[i], d->qpos[i + 1]);
  for (int i = 0; i < 6; ++i) {
    ASSERT_EQ(s[5 + i], std::clamp(d->qvel[i], -10.0, 10.0));
    ASSERT_EQ(s[12 + i], d->qvel[i]);
  }
  ASSERT_EQ(s[11], d->qpos[0]);
}

TEST(HopperTest, ModelStateIsQposClippedQvelRootXAndRawQvel) {
  auto task = testing::LoadTaskOrFail("hopper");
  Env env(task, 5, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  ExpectStateMatchesData(s, env.data());
  for (int t = 0; t < 200; ++t) {
    if (env.Step(Action(t), s).terminated) env.Reset(s);
    ExpectStateMatchesData(s, env.data());
  }
}

TEST(HopperTest, ObservationClipsVelocitiesAtTen) {
  // Reset noise of +-20 puts velocities beyond the clip.
  Env env(testing::LoadTaskOrFail("hopper"), 5, 4000.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  ExpectStateMatchesData(s, env.data());
  int clipped = 0;
  for (int i = 0; i < 6; ++i) clipped += std::abs(env.data()->qvel[i]) > 10.0;
  EXPECT_GT(clipped, 0);
}

// r(s, a, s') and done(s') on the encoded model states agree with Gym's
// formulas evaluated on mjData, over several episodes with terminations.
TEST(HopperTest, RewardAndTerminationMatchTheSimulator) {
  auto task = testing::LoadTaskOrFail("hopper");
  const Task& hopper = task->task();
  Env env(task, 11, 1.0);
  std::vector<double> s(kStateDim), s_next(kStateDim);
  env.Reset(s);
  int terminations = 0;
  for (int t = 0; t < 2000; ++t) {
    const std::vector<double> a = Action(t);
    const double x_before = env.data()->qpos[0];
    const StepResult r = env.Step(a, s_next);
    ASSERT_TRUE(r.status.ok()) << r.status;
    const mjData* d = env.data();
    const std::vector<double> clipped =
        testing::ClipToActionRange(task->spec(), a);
    const double ctrl = testing::SumOfSquares(clipped);
    const double expected = (d->qpos[0] - x_before) / 0.008 + 1.0 - 1e-3 * ctrl;
    ASSERT_NEAR(r.reward, expected, 1e-9) << "step " << t;
    ASSERT_NEAR(hopper.Reward(s, clipped, s_next, task->dt()), expected, 1e-9);
    ASSERT_EQ(r.terminated, !SimHealthy(d)) << "step " << t;
    ASSERT_EQ(hopper.Terminated(s_next), !SimHealthy(d));
    s = s_next;
    if (r.terminated) {
      ++terminations;
      env.Reset(s);
    }
  }
  EXPECT_GT(terminations, 3);
}

TEST(HopperTest, DoneFiresOnEachUnhealthyCondition) {
  const auto loaded = *LoadedTask::Load("hopper");
  const Task& hopper = loaded->task();
  std::vector<double> healthy(kStateDim, 0.0);
  healthy[0] = 1.25;
  EXPECT_FALSE(hopper.Terminated(healthy));
  auto with = [&](int index, double value) {
    std::vector<double> s = healthy;
    s[index] = value;
    return hopper.Terminated(s);
  };
  EXPECT_TRUE(with(0, 0.7));  // z not above 0.7.
  EXPECT_FALSE(with(0, 0.71));
  EXPECT_TRUE(with(1, 0.2));  // Torso angle.
  EXPECT_TRUE(with(1, -0.2));
  EXPECT_FALSE(with(1, 0.19));
  EXPECT_TRUE(with(3, 100.0));  // qpos[4] outside (-100, 100).
  // The unclipped velocity decides, not the clipped observation.
  EXPECT_FALSE(with(5 + 2, 10.0));
  EXPECT_TRUE(with(12 + 2, 100.0));
  EXPECT_TRUE(with(12 + 0, -100.0));  // qvel[0] is checked too.
  EXPECT_TRUE(with(0, std::numeric_limits<double>::quiet_NaN()));
}

TEST(HopperTest, TruncatesAt1000StepsWhenHeldUpright) {
  auto task = testing::LoadTaskOrFail("hopper");
  Env env(task, 0, 0.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  std::vector<double> a(3);
  for (int t = 0; t < 1000; ++t) {
    // PD hold of the joints at 0 keeps the hopper standing on its foot.
    for (int j = 0; j < 3; ++j) a[j] = -2.0 * s[2 + j] - 0.2 * s[8 + j];
    const StepResult r = env.Step(a, s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    ASSERT_FALSE(r.terminated) << "fell at step " << t;
    ASSERT_EQ(r.truncated, t == 999) << "step " << t;
  }
}

TEST(HopperTest, ResetNoiseIsUniformWithinItsBounds) {
  testing::ExpectUniformResetNoiseWithin(testing::LoadTaskOrFail("hopper"),
                                         5e-3, {1.0, 3.0});
}

TEST(HopperTest, SameSeedAndActionsGiveBitIdenticalTrajectories) {
  testing::ExpectBitIdenticalTrajectories(testing::LoadTaskOrFail("hopper"), 9,
                                          300, Action);
}

}  // namespace
}  // namespace shrinkrl
