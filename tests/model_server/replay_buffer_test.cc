#include "model_server/replay_buffer.h"

#include <gtest/gtest.h>

#include <climits>
#include <cmath>
#include <map>
#include <vector>

#include "common/checkpoint.h"

namespace shrinkrl {
namespace {

// Model state [obs0, obs1 | extra]; state[0] of step t is `first + t`.
TaskSpec TestSpec() {
  TaskSpec spec;
  spec.id = "test";
  spec.obs_dim = 2;
  spec.extra_dim = 1;
  spec.act_dim = 1;
  spec.act_low = {-1.0};
  spec.act_high = {1.0};
  return spec;
}

TrajectoryChunk Chunk(int first, int length, int first_step = 0,
                      double action = 0.5) {
  TrajectoryChunk c;
  c.env_id = "test";
  c.state_dim = 3;
  c.act_dim = 1;
  for (int t = 0; t <= length; ++t) {
    c.states.insert(c.states.end(), {double(first + t), 0.0, -1.0});
  }
  for (int t = 0; t < length; ++t) {
    c.actions.push_back(action);
    c.log_probs.push_back(0.0);
    c.rewards.push_back(1.0);
    c.episode_steps.push_back(first_step + t);
  }
  return c;
}

std::vector<int> AllSlots(const ReplayBuffer& b) {
  return b.SlotsWithEpisodeStepAtMost(INT_MAX);
}

TEST(ReplayBufferTest, KeepsOnlyTheMostRecentTransitionsInOrder) {
  ReplayBuffer buffer(3, 1, 10, 0.25, 1);
  for (int first = 0; first < 25; first += 5) {
    ASSERT_TRUE(buffer.Add(Chunk(first, 5), TestSpec()).ok());
  }
  EXPECT_EQ(buffer.size(), 10);
  EXPECT_EQ(buffer.total_added(), 25);
  const std::vector<int> slots = AllSlots(buffer);
  ASSERT_EQ(slots.size(), 10u);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(buffer.state(slots[i])[0], 15 + i);
    EXPECT_EQ(buffer.next_state(slots[i])[0], 16 + i);
  }
}

TEST(ReplayBufferTest, StoresActionsClippedToTheTaskRange) {
  ReplayBuffer buffer(3, 1, 10, 0.25, 1);
  ASSERT_TRUE(buffer.Add(Chunk(0, 1, 0, 3.5), TestSpec()).ok());
  ASSERT_TRUE(buffer.Add(Chunk(0, 1, 0, -2.0), TestSpec()).ok());
  ASSERT_TRUE(buffer.Add(Chunk(0, 1, 0, 0.25), TestSpec()).ok());
  const std::vector<int> slots = AllSlots(buffer);
  EXPECT_EQ(buffer.action(slots[0])[0], 1.0);
  EXPECT_EQ(buffer.action(slots[1])[0], -1.0);
  EXPECT_EQ(buffer.action(slots[2])[0], 0.25);
}

TEST(ReplayBufferTest, MarksOnlyTheLastTransitionOfATerminatedChunk) {
  ReplayBuffer buffer(3, 1, 10, 0.25, 1);
  TrajectoryChunk c = Chunk(0, 3, 7);
  c.terminated = true;
  ASSERT_TRUE(buffer.Add(c, TestSpec()).ok());
  ASSERT_TRUE(buffer.Add(Chunk(10, 2), TestSpec()).ok());
  const std::vector<int> slots = AllSlots(buffer);
  const std::vector<bool> expected = {false, false, true, false, false};
  for (int i = 0; i < 5; ++i)
    EXPECT_EQ(buffer.terminated(slots[i]), expected[i]);
  EXPECT_EQ(buffer.episode_step(slots[2]), 9);
}

TEST(ReplayBufferTest, SplitIsAboutThreeToOne) {
  ReplayBuffer buffer(3, 1, 40'000, 0.25, 7);
  for (int i = 0; i < 400; ++i) {
    ASSERT_TRUE(buffer.Add(Chunk(i * 100, 100), TestSpec()).ok());
  }
  const double val = buffer.ValidationSlots().size();
  const double train = buffer.TrainSlots().size();
  EXPECT_EQ(val + train, 40'000);
  // Binomial std of the fraction is 0.0022; this is 5 of them.
  EXPECT_NEAR(val / 40'000, 0.25, 0.011);
}

TEST(ReplayBufferTest, ATransitionKeepsItsSplitAsTheBufferChanges) {
  ReplayBuffer buffer(3, 1, 100, 0.25, 3);
  ASSERT_TRUE(buffer.Add(Chunk(0, 80), TestSpec()).ok());
  std::map<double, bool> split;
  for (int slot : AllSlots(buffer)) {
    split[buffer.state(slot)[0]] = buffer.is_validation(slot);
  }
  // Wraps around and evicts the oldest 40.
  ASSERT_TRUE(buffer.Add(Chunk(80, 60), TestSpec()).ok());
  int checked = 0;
  for (int slot : AllSlots(buffer)) {
    auto it = split.find(buffer.state(slot)[0]);
    if (it == split.end()) continue;
    EXPECT_EQ(buffer.is_validation(slot), it->second);
    ++checked;
  }
  EXPECT_EQ(checked, 40);
}

TEST(ReplayBufferTest, RejectsAMalformedChunkAndKeepsItsContents) {
  ReplayBuffer buffer(3, 1, 10, 0.25, 1);
  ASSERT_TRUE(buffer.Add(Chunk(0, 4), TestSpec()).ok());
  TrajectoryChunk bad = Chunk(10, 3);
  bad.states.pop_back();
  EXPECT_EQ(buffer.Add(bad, TestSpec()).code(),
            absl::StatusCode::kInvalidArgument);
  TrajectoryChunk nan = Chunk(10, 3);
  nan.states[4] = std::nan("");
  EXPECT_EQ(buffer.Add(nan, TestSpec()).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(buffer.size(), 4);
}

TEST(ReplayBufferTest, CheckpointRestoresContentsSplitAndFutureSplits) {
  ReplayBuffer a(3, 1, 50, 0.25, 11);
  ASSERT_TRUE(a.Add(Chunk(0, 70), TestSpec()).ok());  // Wrapped.
  proto::Checkpoint checkpoint;
  a.ToCheckpoint("buf/", &checkpoint);
  auto decoded = DecodeCheckpoint(EncodeCheckpoint(checkpoint), "test");
  ASSERT_TRUE(decoded.ok());
  ReplayBuffer b(3, 1, 50, 0.25, 999);
  ASSERT_TRUE(b.FromCheckpoint("buf/", *decoded).ok());
  ASSERT_TRUE(a.Add(Chunk(100, 30), TestSpec()).ok());
  ASSERT_TRUE(b.Add(Chunk(100, 30), TestSpec()).ok());
  const std::vector<int> sa = AllSlots(a), sb = AllSlots(b);
  ASSERT_EQ(sa.size(), sb.size());
  for (size_t i = 0; i < sa.size(); ++i) {
    EXPECT_EQ(a.state(sa[i])[0], b.state(sb[i])[0]);
    EXPECT_EQ(a.is_validation(sa[i]), b.is_validation(sb[i]));
  }
  EXPECT_EQ(a.total_added(), b.total_added());
}

TEST(ReplayBufferTest, CheckpointOfAnotherShapeIsAnError) {
  ReplayBuffer a(3, 1, 50, 0.25, 11);
  ASSERT_TRUE(a.Add(Chunk(0, 7), TestSpec()).ok());
  proto::Checkpoint checkpoint;
  a.ToCheckpoint("buf/", &checkpoint);
  ReplayBuffer other_capacity(3, 1, 40, 0.25, 11);
  EXPECT_EQ(other_capacity.FromCheckpoint("buf/", checkpoint).code(),
            absl::StatusCode::kInvalidArgument);
  ReplayBuffer wrong_prefix(3, 1, 50, 0.25, 11);
  EXPECT_FALSE(wrong_prefix.FromCheckpoint("other/", checkpoint).ok());
  EXPECT_EQ(wrong_prefix.size(), 0);
}

}  // namespace
}  // namespace shrinkrl
