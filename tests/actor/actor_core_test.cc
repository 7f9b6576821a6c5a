// ActorCore::SaveTo / LoadFrom: the typed proto::ActorState carries an
// actor between Collect calls bit for bit, and a state that does not fit
// is refused naming what is wrong.
#include "actor/actor_core.h"

#include <memory>
#include <vector>

#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"

namespace shrinkrl {
namespace {

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

std::shared_ptr<const LoadedTask> Hopper() {
  absl::StatusOr<std::shared_ptr<const LoadedTask>> task =
      LoadedTask::Load("hopper");
  EXPECT_TRUE(task.ok()) << task.status();
  return *task;
}

PolicySnapshot ZeroPolicy(const TaskSpec& spec) {
  GaussianPolicy<float> policy(spec.obs_dim, spec.act_dim);
  Rng rng(1);
  policy.Init(rng);
  RunningNormalizer normalizer(spec.obs_dim);
  return MakeSnapshot(3, policy, normalizer);
}

TEST(ActorCoreTest, ARestoredActorCollectsTheSameChunksBitForBit) {
  const auto task = Hopper();
  const ActorOptions options{.num_envs = 2, .seed = 5, .chunk_length = 16};
  ActorCore a(task, options);
  ASSERT_TRUE(a.SetPolicy(ZeroPolicy(task->spec())).ok());
  a.Collect(40);
  proto::Checkpoint c;
  a.SaveTo("actor0", &c);
  EXPECT_TRUE(c.blobs().empty());
  ASSERT_EQ(c.actors().at("actor0").envs_size(), 2);

  ActorCore b(task, {.num_envs = 2, .seed = 99, .chunk_length = 16});
  ASSERT_TRUE(b.LoadFrom("actor0", c).ok());
  EXPECT_EQ(b.policy_version(), a.policy_version());
  ASSERT_TRUE(b.SetPolicy(ZeroPolicy(task->spec())).ok());
  const std::vector<TrajectoryChunk> ca = a.Collect(50), cb = b.Collect(50);
  ASSERT_EQ(ca.size(), cb.size());
  for (size_t i = 0; i < ca.size(); ++i) {
    EXPECT_EQ(ca[i].states, cb[i].states) << "chunk " << i;
    EXPECT_EQ(ca[i].rewards, cb[i].rewards) << "chunk " << i;
    EXPECT_EQ(ca[i].actions, cb[i].actions) << "chunk " << i;
  }
}

TEST(ActorCoreTest, AStateOfAnotherEnvironmentCountIsRefused) {
  const auto task = Hopper();
  ActorCore a(task, {.num_envs = 2, .seed = 5});
  proto::Checkpoint c;
  a.SaveTo("actor0", &c);
  ActorCore one(task, {.num_envs = 1, .seed = 5});
  const absl::Status status = one.LoadFrom("actor0", c);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("2 environments, expected 1"),
            absl::string_view::npos)
      << status;
}

TEST(ActorCoreTest, AStateWithAShortModelStateIsRefusedNamingTheEnvironment) {
  const auto task = Hopper();
  ActorCore a(task, {.num_envs = 2, .seed = 5});
  proto::Checkpoint c;
  a.SaveTo("actor0", &c);
  (*c.mutable_actors())["actor0"]
      .mutable_envs(1)
      ->mutable_state()
      ->RemoveLast();
  const absl::Status status = a.LoadFrom("actor0", c);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("actor0/env1"), absl::string_view::npos)
      << status;
}

}  // namespace
}  // namespace shrinkrl
