// Walker2d task: spec and model, observation layout, reward and termination
// against values computed from mjData, the 1000-step limit, the reset
// distribution, determinism.
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "common/envs/assets.h"
#include "common/envs/env.h"
#include "common/envs/tasks.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/task_test_util.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

constexpr int kStateDim = 18;

std::vector<double> Action(int t) { return testing::SineAction(t, 6, 1.2); }

bool SimHealthy(const mjData* d) {
  return d->qpos[1] > 0.8 && d->qpos[1] < 2.0 && d->qpos[2] > -1.0 &&
         d->qpos[2] < 1.0;
}

void ExpectStateMatchesData(const std::vector<double>& s, const mjData* d) {
  for (int i = 0; i < 8; ++i) ASSERT_EQ(s[i], d->qpos[i + 1]);
  for (int i = 0; i < 9; ++i) {
    ASSERT_EQ(s[8 + i], std::clamp(d->qvel[i], -10.0, 10.0));
  }
  ASSERT_EQ(s[17], d->qpos[0]);
}

TEST(Walker2dTest, SpecAndModelHaveGymDimensions) {
  auto task = testing::LoadTaskOrFail("walker2d");
  const TaskSpec& spec = task->spec();
  EXPECT_EQ(spec.gym_id, "Walker2d-v3");
  EXPECT_EQ(spec.obs_dim, 17);
  EXPECT_EQ(spec.act_dim, 6);
  EXPECT_EQ(spec.model_state_dim(), kStateDim);
  EXPECT_EQ(spec.frame_skip, 4);
  EXPECT_EQ(spec.max_episode_steps, 1000);
  EXPECT_EQ(spec.translation_indices, std::vector<int>{17});
  EXPECT_EQ(spec.act_low, std::vector<double>(6, -1.0));
  EXPECT_EQ(spec.act_high, std::vector<double>(6, 1.0));
  const mjModel* m = task->model();
  EXPECT_EQ(m->nq, 9);
  EXPECT_EQ(m->nv, 9);
  EXPECT_EQ(m->nu, 6);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_DOUBLE_EQ(task->dt(), 0.008);
  EXPECT_EQ(m->qpos0[1], 1.25);
}

TEST(Walker2dTest, ModelStateIsQposClippedQvelAndRootX) {
  auto task = testing::LoadTaskOrFail("walker2d");
  Env env(task, 5, 1.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  ExpectStateMatchesData(s, env.data());
  for (int t = 0; t < 200; ++t) {
    if (env.Step(Action(t), s).terminated) env.Reset(s);
    ExpectStateMatchesData(s, env.data());
  }
  Env wild(task, 5, 4000.0);  // Velocities of +-20: beyond the clip.
  wild.Reset(s);
  ExpectStateMatchesData(s, wild.data());
  int clipped = 0;
  for (int i = 0; i < 9; ++i) clipped += std::abs(wild.data()->qvel[i]) > 10;
  EXPECT_GT(clipped, 0);
}

TEST(Walker2dTest, RewardAndTerminationMatchTheSimulator) {
  auto task = testing::LoadTaskOrFail("walker2d");
  const Task& walker = task->task();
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
    ASSERT_NEAR(walker.Reward(s, clipped, s_next, task->dt()), expected, 1e-9);
    ASSERT_EQ(r.terminated, !SimHealthy(d)) << "step " << t;
    ASSERT_EQ(walker.Terminated(s_next), !SimHealthy(d));
    s = s_next;
    if (r.terminated) {
      ++terminations;
      env.Reset(s);
    }
  }
  EXPECT_GT(terminations, 3);
}

TEST(Walker2dTest, DoneFiresOnEachUnhealthyCondition) {
  const auto loaded = *LoadedTask::Load("walker2d");
  const Task& walker = loaded->task();
  std::vector<double> healthy(kStateDim, 0.0);
  healthy[0] = 1.25;
  EXPECT_FALSE(walker.Terminated(healthy));
  auto with = [&](int index, double value) {
    std::vector<double> s = healthy;
    s[index] = value;
    return walker.Terminated(s);
  };
  EXPECT_TRUE(with(0, 0.8));
  EXPECT_FALSE(with(0, 0.81));
  EXPECT_TRUE(with(0, 2.0));
  EXPECT_FALSE(with(0, 1.99));
  EXPECT_TRUE(with(1, 1.0));
  EXPECT_TRUE(with(1, -1.0));
  EXPECT_FALSE(with(1, 0.99));
  EXPECT_FALSE(with(8, 10.0));  // Velocities do not matter.
  EXPECT_TRUE(with(0, std::numeric_limits<double>::quiet_NaN()));
}

TEST(Walker2dTest, TruncatesAt1000StepsWhenItNeverFalls) {
  // Balancing the walker takes a controller; without gravity it simply
  // stays upright, which isolates the episode limit.
  std::ifstream in(*FindAsset("walker2d.xml"));
  std::stringstream xml;
  xml << in.rdbuf();
  std::string text = xml.str();
  const std::string option = R"(<option integrator="RK4")";
  const size_t at = text.find(option);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, option.size(), option + R"( gravity="0 0 0")");
  const std::string path =
      testing::MakeTempDir("walker2d_test") + "/walker2d_no_gravity.xml";
  std::ofstream(path) << text;
  auto loaded = LoadedTask::LoadWithModel("walker2d", path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  Env env(*loaded, 0, 0.0);
  std::vector<double> s(kStateDim);
  env.Reset(s);
  const std::vector<double> zero(6, 0.0);
  for (int t = 0; t < 1000; ++t) {
    const StepResult r = env.Step(zero, s);
    ASSERT_TRUE(r.status.ok()) << r.status;
    ASSERT_FALSE(r.terminated) << "step " << t;
    ASSERT_EQ(r.truncated, t == 999) << "step " << t;
  }
}

TEST(Walker2dTest, ResetNoiseIsUniformWithinItsBounds) {
  testing::ExpectUniformResetNoiseWithin(testing::LoadTaskOrFail("walker2d"),
                                         5e-3, {1.0, 3.0});
}

TEST(Walker2dTest, SameSeedAndActionsGiveBitIdenticalTrajectories) {
  testing::ExpectBitIdenticalTrajectories(testing::LoadTaskOrFail("walker2d"),
                                          9, 300, Action);
}

}  // namespace
}  // namespace shrinkrl
