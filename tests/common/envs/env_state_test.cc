// Env::SaveState / RestoreState: a restored environment continues bit for
// bit, on every task (contacts, RK4 and Euler integrators included).
#include <cmath>
#include <vector>

#include "common/envs/env.h"
#include "common/envs/tasks.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"

namespace shrinkrl {
namespace {

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

std::vector<double> Action(int t, int dim) {
  std::vector<double> a(dim);
  for (int j = 0; j < dim; ++j) a[j] = 0.8 * std::sin(0.37 * t * (j + 1) + j);
  return a;
}

TEST(EnvStateTest, RestoredEnvironmentContinuesBitForBitOnEveryTask) {
  for (const BuiltinTask& builtin : BuiltinTasks()) {
    SCOPED_TRACE(builtin.file.task.id());
    auto loaded = LoadedTask::Load(builtin.file.task.id());
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    const TaskSpec& spec = (*loaded)->spec();
    Env a(*loaded, 11, 1.0);
    std::vector<double> sa(spec.model_state_dim()), sb(sa.size());
    a.Reset(sa);
    int t = 0;
    for (; t < 30; ++t) {
      const StepResult r = a.Step(Action(t, spec.act_dim), sa);
      ASSERT_TRUE(r.status.ok());
      if (r.terminated || r.truncated) a.Reset(sa);
    }
    Env b(*loaded, 999, 1.0);  // Another seed: the state must carry the RNG.
    ASSERT_TRUE(b.RestoreState(a.SaveState()).ok());
    EXPECT_EQ(b.elapsed_steps(), a.elapsed_steps());
    for (; t < 80; ++t) {
      const StepResult ra = a.Step(Action(t, spec.act_dim), sa);
      const StepResult rb = b.Step(Action(t, spec.act_dim), sb);
      ASSERT_EQ(sa, sb) << "step " << t;
      ASSERT_EQ(ra.reward, rb.reward);
      ASSERT_EQ(ra.terminated, rb.terminated);
      if (ra.terminated || ra.truncated) {
        a.Reset(sa);
        b.Reset(sb);
        ASSERT_EQ(sa, sb);  // Same reset draws.
      }
    }
  }
}

TEST(EnvStateTest, StateOfAnotherTaskIsRejected) {
  auto hopper = LoadedTask::Load("hopper");
  auto cheetah = LoadedTask::Load("halfcheetah");
  ASSERT_TRUE(hopper.ok() && cheetah.ok());
  Env a(*hopper, 1, 1.0), b(*cheetah, 1, 1.0);
  std::vector<double> s(a.spec().model_state_dim());
  a.Reset(s);
  EXPECT_EQ(b.RestoreState(a.SaveState()).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(b.RestoreState(proto::EnvState()).ok());
  EXPECT_FALSE(b.RestoreLegacyState("").ok());
}

TEST(EnvStateTest, StateWithAMissingEntryIsRejectedNamingItAndChangesNothing) {
  auto hopper = LoadedTask::Load("hopper");
  ASSERT_TRUE(hopper.ok());
  Env a(*hopper, 1, 1.0);
  std::vector<double> s(a.spec().model_state_dim());
  a.Reset(s);
  const proto::EnvState before = a.SaveState();
  proto::EnvState cut = before;
  cut.mutable_qvel()->RemoveLast();
  const absl::Status status = a.RestoreState(cut);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("qvel"), absl::string_view::npos) << status;
  EXPECT_EQ(a.SaveState().SerializeAsString(), before.SerializeAsString());
}

}  // namespace
}  // namespace shrinkrl
