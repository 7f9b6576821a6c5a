// Env and LoadedTask: model loading errors, the documented reset/step order
// (bit-for-bit against hand-written MuJoCo calls), clipping, truncation,
// determinism, and MuJoCo failures turned into statuses.
#include "common/envs/env.h"

#include <mujoco/mujoco.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/envs/assets.h"
#include "common/envs/mujoco_errors.h"
#include "common/envs/tasks.h"
#include "gmock/gmock.h"
#include "gtest/gtest-spi.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

std::shared_ptr<const LoadedTask> MustLoad(const std::string& id) {
  auto loaded = LoadedTask::Load(id);
  EXPECT_TRUE(loaded.ok()) << loaded.status();
  return loaded.ok() ? *loaded : nullptr;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string WriteTempModel(const std::string& name, const std::string& xml) {
  const std::string path = testing::MakeTempDir("env_test") + "/" + name;
  std::ofstream(path) << xml;
  return path;
}

// The hopper model with `from` replaced by `to` (must occur once).
std::string HopperVariant(const std::string& from, const std::string& to) {
  std::string xml = ReadFile(*FindAsset("hopper.xml"));
  const size_t at = xml.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) xml.replace(at, from.size(), to);
  return WriteTempModel("hopper_variant.xml", xml);
}

std::vector<double> Action(int t, int dim) {
  std::vector<double> a(dim);
  for (int j = 0; j < dim; ++j) a[j] = 0.8 * std::sin(0.3 * t * (j + 1) + j);
  return a;
}

TEST(LoadedTaskTest, LoadUnknownIdFailsListingKnownIds) {
  auto loaded = LoadedTask::Load("no_such_task");
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(loaded.status().message(), HasSubstr("no_such_task"));
  EXPECT_THAT(loaded.status().message(), HasSubstr("hopper"));
}

TEST(LoadedTaskTest, MissingModelFileFailsNamingTheFile) {
  auto loaded = LoadedTask::LoadWithModel("hopper", "/nonexistent/hopper.xml");
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(loaded.status().message(), HasSubstr("/nonexistent/hopper.xml"));
}

TEST(LoadedTaskTest, MalformedModelFileFailsWithMujocosReason) {
  const std::string path =
      WriteTempModel("broken.xml", "<mujoco><worldbody><body></mujoco>");
  auto loaded = LoadedTask::LoadWithModel("hopper", path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr(path));
  EXPECT_THAT(loaded.status().message(), HasSubstr("XML"));
}

TEST(LoadedTaskTest, InvalidModelAttributeFailsWithMujocosReason) {
  // MuJoCo 2.2 requires ctrllimited with ctrlrange: the classic old-Gym slip.
  const std::string path = HopperVariant(
      R"(<motor ctrllimited="true" ctrlrange="-1 1"/>)", R"(<motor/>)");
  auto loaded = LoadedTask::LoadWithModel("hopper", path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr(path));
  EXPECT_THAT(loaded.status().message(), HasSubstr("ctrllimited"));
}

TEST(LoadedTaskTest, ModelThatLacksWhatTheTaskReadsIsRejected) {
  // Swimmer's observation reads qpos[2:]; Reacher's reads bodies Hopper's
  // model lacks.
  auto loaded = LoadedTask::LoadWithModel("reacher", *FindAsset("hopper.xml"));
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr("reacher.textproto"));
  EXPECT_THAT(loaded.status().message(), HasSubstr("no body 'fingertip'"));
}

TEST(LoadedTaskTest, DtIsFrameSkipTimesTimestep) {
  auto hopper = MustLoad("hopper");
  EXPECT_DOUBLE_EQ(hopper->dt(), 4 * 0.002);
  auto cheetah = MustLoad("halfcheetah");
  EXPECT_DOUBLE_EQ(cheetah->dt(), 5 * 0.01);
}

TEST(EnvTest, ResetWithZeroNoiseGivesQpos0AndZeroVelocity) {
  for (const char* id : {"hopper", "walker2d", "halfcheetah", "swimmer"}) {
    auto task = MustLoad(id);
    Env env(task, 7, 0.0);
    std::vector<double> s(env.spec().model_state_dim());
    env.Reset(s);
    const mjModel* m = task->model();
    for (int i = 0; i < m->nq; ++i) EXPECT_EQ(env.data()->qpos[i], m->qpos0[i]);
    for (int i = 0; i < m->nv; ++i) EXPECT_EQ(env.data()->qvel[i], 0.0);
  }
}

// The documented order, spelled out with raw MuJoCo calls on a second
// mjData: mj_resetData, qpos0/zero velocity, mj_forward; then per step
// ctrl = clip(a), frame_skip x mj_step.
TEST(EnvTest, StepFollowsTheDocumentedOrderBitForBit) {
  auto task = MustLoad("hopper");
  const mjModel* m = task->model();
  Env env(task, 0, 0.0);
  std::vector<double> s(env.spec().model_state_dim());
  env.Reset(s);
  mjData* d = mj_makeData(m);
  mj_resetData(m, d);
  mj_forward(m, d);
  for (int t = 0; t < 30; ++t) {
    std::vector<double> a = Action(t, 3);
    a[0] *= 2.0;  // Leaves the range on some steps: exercises the clip.
    ASSERT_TRUE(env.Step(a, s).status.ok());
    for (int j = 0; j < 3; ++j) d->ctrl[j] = std::clamp(a[j], -1.0, 1.0);
    for (int k = 0; k < 4; ++k) mj_step(m, d);
    ASSERT_EQ(std::memcmp(env.data()->qpos, d->qpos, m->nq * sizeof(mjtNum)), 0)
        << "step " << t;
    ASSERT_EQ(std::memcmp(env.data()->qvel, d->qvel, m->nv * sizeof(mjtNum)), 0)
        << "step " << t;
  }
  mj_deleteData(d);
}

TEST(EnvTest, ActionsOutsideTheRangeAreClipped) {
  auto task = MustLoad("hopper");
  Env clipped(task, 0, 0.0);
  Env inside(task, 0, 0.0);
  std::vector<double> s1(18), s2(18);
  clipped.Reset(s1);
  inside.Reset(s2);
  const std::vector<double> big = {5.0, -7.0, 1.5};
  const std::vector<double> edge = {1.0, -1.0, 1.0};
  const StepResult r1 = clipped.Step(big, s1);
  const StepResult r2 = inside.Step(edge, s2);
  EXPECT_EQ(s1, s2);
  // The control cost is charged on the clipped action.
  EXPECT_EQ(r1.reward, r2.reward);
  EXPECT_EQ(clipped.data()->ctrl[0], 1.0);
  EXPECT_EQ(clipped.data()->ctrl[1], -1.0);
}

TEST(EnvTest, SameSeedAndActionsGiveBitIdenticalTrajectories) {
  auto task = MustLoad("walker2d");
  Env a(task, 42, 1.0);
  Env b(task, 42, 1.0);
  std::vector<double> sa(18), sb(18);
  a.Reset(sa);
  b.Reset(sb);
  ASSERT_EQ(sa, sb);
  for (int t = 0; t < 200; ++t) {
    const std::vector<double> act = Action(t, 6);
    const StepResult ra = a.Step(act, sa);
    const StepResult rb = b.Step(act, sb);
    ASSERT_EQ(sa, sb) << "step " << t;
    ASSERT_EQ(ra.reward, rb.reward);
    ASSERT_EQ(ra.terminated, rb.terminated);
    if (ra.terminated) {
      a.Reset(sa);
      b.Reset(sb);
      ASSERT_EQ(sa, sb);
    }
  }
}

TEST(EnvTest, DifferentSeedsGiveDifferentResets) {
  auto task = MustLoad("hopper");
  Env a(task, 1, 1.0);
  Env b(task, 2, 1.0);
  std::vector<double> sa(18), sb(18);
  a.Reset(sa);
  b.Reset(sb);
  EXPECT_NE(sa, sb);
}

TEST(EnvTest, ConsecutiveResetsDrawFreshNoise) {
  auto task = MustLoad("hopper");
  Env env(task, 1, 1.0);
  std::vector<double> s1(18), s2(18);
  env.Reset(s1);
  env.Reset(s2);
  EXPECT_NE(s1, s2);
}

TEST(EnvTest, EnvsOnThreadsSharingOneModelMatchASequentialRun) {
  auto task = MustLoad("halfcheetah");
  auto run = [&](uint64_t seed, std::vector<double>* out) {
    Env env(task, seed, 1.0);
    std::vector<double> s(18);
    env.Reset(s);
    for (int t = 0; t < 300; ++t) env.Step(Action(t, 6), s);
    *out = s;
  };
  std::vector<double> expected0, expected1, got0, got1;
  run(10, &expected0);
  run(11, &expected1);
  std::thread t0(run, 10, &got0);
  std::thread t1(run, 11, &got1);
  t0.join();
  t1.join();
  EXPECT_EQ(got0, expected0);
  EXPECT_EQ(got1, expected1);
}

TEST(EnvTest, TruncatesExactlyAtTheEpisodeLimit) {
  auto task = MustLoad("halfcheetah");
  Env env(task, 3, 1.0);
  std::vector<double> s(18);
  env.Reset(s);
  const std::vector<double> zero(6, 0.0);
  for (int t = 0; t < 1000; ++t) {
    const StepResult r = env.Step(zero, s);
    ASSERT_TRUE(r.status.ok());
    EXPECT_EQ(r.truncated, t == 999) << "step " << t;
  }
  EXPECT_EQ(env.elapsed_steps(), 1000);
}

TEST(EnvTest, StepBeforeResetFails) {
  Env env(MustLoad("hopper"), 0, 0.0);
  std::vector<double> s(18);
  const StepResult r = env.Step(std::vector<double>(3, 0.0), s);
  EXPECT_EQ(r.status.code(), absl::StatusCode::kFailedPrecondition);
}

TEST(EnvTest, NanActionGivesInvalidArgumentAndNeedsReset) {
  Env env(MustLoad("hopper"), 0, 0.0);
  std::vector<double> s(18);
  env.Reset(s);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const StepResult r = env.Step(std::vector<double>{0.0, nan, 0.0}, s);
  EXPECT_EQ(r.status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status.message(), HasSubstr("action[1]"));
  EXPECT_FALSE(env.Step(std::vector<double>(3, 0.0), s).status.ok());
  env.Reset(s);
  EXPECT_TRUE(env.Step(std::vector<double>(3, 0.0), s).status.ok());
}

TEST(EnvTest, InstabilityGivesNonOkStatusAndResetRecovers) {
  // A huge gear makes the integrator blow up within a few steps; MuJoCo
  // warns (bad qacc) instead of aborting, and the step reports it.
  const std::string path = HopperVariant(R"(joint="thigh_joint" gear="200")",
                                         R"(joint="thigh_joint" gear="1e30")");
  auto loaded = LoadedTask::LoadWithModel("hopper", path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  Env env(*loaded, 0, 0.0);
  std::vector<double> s(18);
  env.Reset(s);
  testing::AllowMujocoMessages allow;
  StepResult r;
  int t = 0;
  for (; t < 50 && r.status.ok(); ++t) {
    r = env.Step(std::vector<double>{1.0, 0.0, 0.0}, s);
  }
  ASSERT_FALSE(r.status.ok()) << "no instability within 50 steps";
  EXPECT_EQ(r.status.code(), absl::StatusCode::kInternal);
  EXPECT_THAT(r.status.message(), HasSubstr("MuJoCo"));
  EXPECT_THAT(r.status.message(), HasSubstr("reset"));
  EXPECT_GT(allow.count(), 0);
  env.Reset(s);
  for (double v : s) EXPECT_TRUE(std::isfinite(v));
}

TEST(MujocoErrorsTest, MujocoErrorBecomesAStatusInsteadOfExit) {
  testing::AllowMujocoMessages allow;
  const absl::Status status =
      CallMujoco("a deliberate error", [] { mju_error("deliberate failure"); });
  EXPECT_EQ(status.code(), absl::StatusCode::kInternal);
  EXPECT_THAT(status.message(), HasSubstr("a deliberate error"));
  EXPECT_THAT(status.message(), HasSubstr("deliberate failure"));
  EXPECT_EQ(allow.count(), 1);
}

TEST(MujocoErrorsTest, MujocoWarningBecomesAStatus) {
  testing::AllowMujocoMessages allow;
  const absl::Status status =
      CallMujoco("a deliberate warning", [] { mju_warning("odd thing"); });
  EXPECT_EQ(status.code(), absl::StatusCode::kInternal);
  EXPECT_THAT(status.message(), HasSubstr("odd thing"));
}

TEST(MujocoErrorsTest, WarningsAreCapturedPerThread) {
  testing::AllowMujocoMessages allow;
  absl::Status other_thread;
  const absl::Status this_thread = CallMujoco("outer", [&] {
    std::thread t([&] {
      other_thread =
          CallMujoco("inner", [] { mju_warning("from the other thread"); });
    });
    t.join();
  });
  EXPECT_TRUE(this_thread.ok()) << this_thread;
  EXPECT_THAT(other_thread.message(), HasSubstr("from the other thread"));
}

TEST(MujocoGuardTest, UnexpectedMujocoWarningFailsTheTest) {
  EXPECT_NONFATAL_FAILURE(
      CallMujoco("unguarded", [] { mju_warning("not allowed here"); })
          .IgnoreError(),
      "unexpected MuJoCo warning: not allowed here");
}

}  // namespace
}  // namespace shrinkrl
