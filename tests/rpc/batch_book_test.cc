// The learner service's bookkeeping without the streams (BatchBook, called
// as the service's RPCs would call it): grants, their hand-over when an
// actor leaves or falls silent, and chunks of a subscription that has ended
// or of a grant that was taken back. The same
// behaviour through real gRPC is learner_service_test.cc's.
#include "learner/rpc/batch_book.h"

#include <algorithm>
#include <memory>
#include <vector>

#include "actor/actor_core.h"
#include "gtest/gtest.h"
#include "learner/learner.h"

namespace shrinkrl {
namespace {

class BatchBookTest : public ::testing::Test {
 protected:
  void SetUp() override {
    task_ = *LoadedTask::Load("hopper");
    learner_ = *Learner::Create(TrainConfig{}, task_);
    book_ = std::make_unique<BatchBook>(
        task_, LearnerServiceOptions{.run_id = "test-run", .batch_steps = 200});
  }

  PolicySnapshot Snapshot(int64_t version) const {
    PolicySnapshot s = learner_->Snapshot();
    s.version = version;
    return s;
  }

  int Subscribe(int actor_id) {
    proto::SubscribeRequest r;
    r.set_actor_id(actor_id);
    r.set_env_id("hopper");
    r.set_spec_hash(task_->spec_hash());
    absl::StatusOr<int> id = book_->Subscribe(r);
    EXPECT_TRUE(id.ok()) << id.status();
    return id.value_or(-1);
  }

  static proto::StreamHeader Header(int actor_id) {
    proto::StreamHeader h;
    h.set_actor_id(actor_id);
    h.set_run_id("test-run");
    return h;
  }

  // Real chunks of `actor_id` acting with `version`, `steps` steps in all
  // (cut where episodes end).
  std::vector<TrajectoryChunk> Chunks(int actor_id, int steps,
                                      int64_t version = 0) {
    ActorCore core(task_, ActorOptions{.actor_id = actor_id, .seed = 3});
    EXPECT_TRUE(core.SetPolicy(Snapshot(version)).ok());
    return core.Collect(steps);
  }

  // Chunks(actor_id, steps, version) offered in order: whether all were
  // admitted, or the first error.
  absl::StatusOr<bool> Offer(int actor_id, int64_t subscription, int steps,
                             int64_t version = 0) {
    bool admitted = true;
    for (TrajectoryChunk& c : Chunks(actor_id, steps, version)) {
      absl::StatusOr<bool> one =
          book_->Offer(Header(actor_id), subscription, std::move(c));
      if (!one.ok()) return one;
      admitted = admitted && *one;
    }
    return admitted;
  }

  static int64_t Granted(const std::vector<proto::PolicyUpdate>& updates,
                         int actor_id) {
    int64_t steps = 0;
    for (const proto::PolicyUpdate& u : updates) {
      if (u.actor_id() == actor_id) steps += u.grant_steps();
    }
    return steps;
  }

  std::shared_ptr<const LoadedTask> task_;
  std::unique_ptr<Learner> learner_;
  std::unique_ptr<BatchBook> book_;
};

TEST_F(BatchBookTest, GrantsSplitTheBatchAndItClosesOnceEveryGrantArrived) {
  Subscribe(0);
  Subscribe(1);
  const int64_t push0 = *book_->BindPush(Header(0));
  const int64_t push1 = *book_->BindPush(Header(1));
  book_->Open(Snapshot(0));
  ASSERT_TRUE(book_->StartGranting());
  const std::vector<proto::PolicyUpdate> grants = book_->Rebalance();
  EXPECT_EQ(Granted(grants, 0), 100);
  EXPECT_EQ(Granted(grants, 1), 100);
  EXPECT_TRUE(book_->Rebalance().empty()) << "nothing more is lacking";

  ASSERT_TRUE(*Offer(1, push1, 100));
  ASSERT_TRUE(*Offer(0, push0, 60));
  EXPECT_FALSE(book_->Complete()) << "actor 0 still owes 40 steps";
  ASSERT_TRUE(*Offer(0, push0, 40));
  ASSERT_TRUE(book_->Complete());

  const CollectedBatch batch = book_->Close(0);
  std::vector<int> ids;
  for (const TrajectoryChunk& c : batch.chunks) ids.push_back(c.actor_id);
  EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end())) << "ordered by actor";
  EXPECT_EQ(book_->counters().status.steps_by_actor().at(0), 100);
  EXPECT_EQ(book_->counters().status.steps_by_actor().at(1), 100);
  EXPECT_EQ(book_->counters().status.env_steps(), 200);
  EXPECT_EQ(book_->open_steps(), 0);
}

TEST_F(BatchBookTest, WhatALeavingActorOwedIsGrantedToTheOthers) {
  Subscribe(0);
  Subscribe(1);
  const int64_t push0 = *book_->BindPush(Header(0));
  book_->Open(Snapshot(0));
  ASSERT_TRUE(book_->StartGranting());
  book_->Rebalance();
  ASSERT_TRUE(*Offer(0, push0, 100));
  ASSERT_TRUE(
      *Offer(0, push0, 30));  // Beyond its grant: admitted all the same.
  book_->Unsubscribe(1);
  // 130 steps are open; actor 1's 100 died with its stream.
  const std::vector<proto::PolicyUpdate> regrant = book_->Rebalance();
  EXPECT_EQ(Granted(regrant, 0), 70);
  EXPECT_EQ(Granted(regrant, 1), 0);
  EXPECT_FALSE(book_->Complete());
  ASSERT_TRUE(*Offer(0, push0, 70));
  EXPECT_TRUE(book_->Complete());
}

TEST_F(BatchBookTest, AChunkOfAnEndedSubscriptionIsStaleAndEndsItsStream) {
  Subscribe(0);
  const int64_t old_push = *book_->BindPush(Header(0));
  book_->Open(Snapshot(0));
  book_->Unsubscribe(0);
  Subscribe(0);  // The same id, a new subscription.
  absl::StatusOr<bool> offered = Offer(0, old_push, 50);
  EXPECT_EQ(offered.status().code(), absl::StatusCode::kFailedPrecondition)
      << offered.status();
  EXPECT_EQ(book_->open_steps(), 0);
  EXPECT_EQ(book_->counters().stale_by_reason["unsubscribed"], 1);
  // The new subscription has a push stream of its own.
  const absl::StatusOr<int64_t> new_push = book_->BindPush(Header(0));
  ASSERT_TRUE(new_push.ok()) << new_push.status();
  EXPECT_NE(*new_push, old_push);
  EXPECT_TRUE(*Offer(0, *new_push, 50));
}

// An actor that subscribed and sends nothing for --grant-timeout loses
// what it owes to the actor that pushes; the batch is that actor's alone.
TEST_F(BatchBookTest, ASilentActorsGrantIsTakenBackAndGrantedToTheOthers) {
  Subscribe(0);
  Subscribe(1);  // Silent: it never pushes.
  const int64_t push0 = *book_->BindPush(Header(0));
  book_->Open(Snapshot(0));
  ASSERT_TRUE(book_->StartGranting());
  book_->Rebalance();
  ASSERT_TRUE(*Offer(0, push0, 100));
  book_->RevokeSilentGrants(absl::Now() + absl::Seconds(30));
  EXPECT_TRUE(book_->Rebalance().empty()) << "not silent for 60 s yet";

  book_->RevokeSilentGrants(absl::Now() + absl::Seconds(61));
  EXPECT_EQ(book_->counters().status.revoked_grants(), 1);
  const std::vector<proto::PolicyUpdate> regrant = book_->Rebalance();
  EXPECT_EQ(Granted(regrant, 0), 100);
  EXPECT_EQ(Granted(regrant, 1), 0);
  ASSERT_TRUE(*Offer(0, push0, 100));
  ASSERT_TRUE(book_->Complete());
  const CollectedBatch batch = book_->Close(0);
  int64_t steps = 0;
  for (const TrajectoryChunk& c : batch.chunks) {
    EXPECT_EQ(c.actor_id, 0);
    steps += c.length();
  }
  EXPECT_EQ(steps, 200);
}

// The silent actor keeps its subscription but is granted nothing more
// until it pushes; what it then sends without a grant is stale, and once
// it has pushed it shares the next batch again.
TEST_F(BatchBookTest, ARevokedActorIsGrantedAgainOnlyOnceItHasPushed) {
  Subscribe(0);
  Subscribe(1);
  const int64_t push0 = *book_->BindPush(Header(0));
  const int64_t push1 = *book_->BindPush(Header(1));
  book_->Open(Snapshot(0));
  ASSERT_TRUE(book_->StartGranting());
  book_->Rebalance();
  ASSERT_TRUE(*Offer(0, push0, 100));
  book_->RevokeSilentGrants(absl::Now() + absl::Seconds(61));
  book_->Rebalance();
  ASSERT_TRUE(*Offer(0, push0, 100));
  ASSERT_TRUE(book_->Complete());
  book_->Close(0);

  book_->Open(Snapshot(1));
  const std::vector<proto::PolicyUpdate> next = book_->Rebalance();
  EXPECT_EQ(Granted(next, 0), 200) << "the silent actor is not granted";
  EXPECT_EQ(Granted(next, 1), 0);
  TrajectoryChunk late = Chunks(1, 50, 1).front();
  const int64_t late_steps = late.length();
  EXPECT_FALSE(*book_->Offer(Header(1), push1, std::move(late)));
  EXPECT_EQ(book_->counters().stale_by_reason["grant_revoked"], 1);
  EXPECT_EQ(book_->counters().status.stale_steps(), late_steps);
  EXPECT_EQ(book_->open_steps(), 0);
  ASSERT_TRUE(*Offer(0, push0, 200, 1));
  ASSERT_TRUE(book_->Complete());
  book_->Close(1);

  book_->Open(Snapshot(2));
  const std::vector<proto::PolicyUpdate> shared = book_->Rebalance();
  EXPECT_EQ(Granted(shared, 0), 100);
  EXPECT_EQ(Granted(shared, 1), 100) << "it pushed, so it is granted again";
}

// With nobody else to take them, the silent actor's steps stay its own.
TEST_F(BatchBookTest, TheOnlyActorsGrantIsNotTakenBack) {
  Subscribe(0);
  const int64_t push0 = *book_->BindPush(Header(0));
  book_->Open(Snapshot(0));
  ASSERT_TRUE(book_->StartGranting());
  EXPECT_EQ(Granted(book_->Rebalance(), 0), 200);
  book_->RevokeSilentGrants(absl::Now() + absl::Hours(1));
  EXPECT_EQ(book_->counters().status.revoked_grants(), 0);
  ASSERT_TRUE(*Offer(0, push0, 200));
  EXPECT_TRUE(book_->Complete());
}

// With a lag window, a chunk of a version before the first one published
// (a peer's made-up -1) would have reached the first batch.
TEST_F(BatchBookTest, AChunkOfANegativeVersionIsRejected) {
  book_ = std::make_unique<BatchBook>(
      task_,
      LearnerServiceOptions{
          .run_id = "test-run", .batch_steps = 200, .max_policy_lag = 2});
  Subscribe(0);
  const int64_t push = *book_->BindPush(Header(0));
  TrajectoryChunk chunk = Chunks(0, 50).front();
  chunk.policy_version = -1;
  const absl::StatusOr<bool> offered =
      book_->Offer(Header(0), push, std::move(chunk));
  EXPECT_EQ(offered.status().code(), absl::StatusCode::kInvalidArgument)
      << (offered.ok() ? "admitted" : offered.status().ToString());
  book_->Open(Snapshot(0));
  EXPECT_EQ(book_->open_steps(), 0);
}

}  // namespace
}  // namespace shrinkrl
