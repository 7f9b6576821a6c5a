// What one Subscribe stream holds back while its reader is slow
// (UpdateQueue): the folding rules, and, over random update sequences and
// write timings, that the actor ends up owing what it would have owed had
// it read every update (GrantQuota, the actor's own bookkeeping, as the
// model).
#include "learner/rpc/update_queue.h"

#include <string>
#include <vector>

#include "actor/grant_quota.h"
#include "common/random.h"
#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

proto::PolicyUpdate Update(int64_t version, int64_t grant,
                           const std::string& run_id = "run") {
  proto::PolicyUpdate u;
  u.set_run_id(run_id);
  u.mutable_policy()->set_version(version);
  u.mutable_policy()->add_params(static_cast<float>(version));
  u.set_grant_steps(grant);
  return u;
}

TEST(UpdateQueueTest, AnUpdateIsWrittenAtOnceWhenNoneIsInFlight) {
  UpdateQueue q;
  q.Push(Update(1, 100));
  const proto::PolicyUpdate* u = q.StartWrite();
  ASSERT_NE(u, nullptr);
  EXPECT_EQ(u->grant_steps(), 100);
  EXPECT_TRUE(q.writing());
  EXPECT_FALSE(q.waiting());
}

TEST(UpdateQueueTest, OneWriteIsInFlightAtATime) {
  UpdateQueue q;
  q.Push(Update(1, 100));
  ASSERT_NE(q.StartWrite(), nullptr);
  q.Push(Update(2, 100));
  EXPECT_EQ(q.StartWrite(), nullptr);
  q.WriteDone();
  const proto::PolicyUpdate* u = q.StartWrite();
  ASSERT_NE(u, nullptr);
  EXPECT_EQ(u->policy().version(), 2);
}

TEST(UpdateQueueTest, ANewVersionReplacesTheWaitingUpdate) {
  UpdateQueue q;
  q.Push(Update(1, 100));
  ASSERT_NE(q.StartWrite(), nullptr);
  for (int v = 2; v <= 50; ++v) q.Push(Update(v, 10));
  q.WriteDone();
  const proto::PolicyUpdate* u = q.StartWrite();
  ASSERT_NE(u, nullptr);
  EXPECT_EQ(u->policy().version(), 50);
  EXPECT_EQ(u->policy().params(0), 50.0f);
  EXPECT_EQ(u->grant_steps(), 10);
  q.WriteDone();
  EXPECT_EQ(q.StartWrite(), nullptr);
}

TEST(UpdateQueueTest, TheSameVersionAddsItsGrantAndUnboundedStaysUnbounded) {
  UpdateQueue q;
  q.Push(Update(1, 100));
  ASSERT_NE(q.StartWrite(), nullptr);
  q.Push(Update(2, 30));
  q.Push(Update(2, 12));
  q.WriteDone();
  EXPECT_EQ(q.StartWrite()->grant_steps(), 42);
  q.Push(Update(3, -1));
  q.Push(Update(3, 12));
  q.WriteDone();
  EXPECT_EQ(q.StartWrite()->grant_steps(), -1);
}

TEST(UpdateQueueTest, AnotherRunsUpdateOfTheSameVersionReplaces) {
  UpdateQueue q;
  q.Push(Update(1, 100));
  ASSERT_NE(q.StartWrite(), nullptr);
  q.Push(Update(2, 30, "old"));
  q.Push(Update(2, 12, "new"));
  q.WriteDone();
  const proto::PolicyUpdate* u = q.StartWrite();
  EXPECT_EQ(u->run_id(), "new");
  EXPECT_EQ(u->grant_steps(), 12);
}

TEST(UpdateQueueTest, FinishedIsKeptWhenALaterUpdateFolds) {
  UpdateQueue q;
  q.Push(Update(1, 100));
  ASSERT_NE(q.StartWrite(), nullptr);
  proto::PolicyUpdate last = Update(2, 0);
  last.set_finished(true);
  q.Push(last);
  q.Push(Update(2, 0));
  q.WriteDone();
  EXPECT_TRUE(q.StartWrite()->finished());
}

TEST(UpdateQueueTest, ReadingTheFoldedUpdatesOwesWhatReadingEveryOneWould) {
  Rng rng(20261224);
  for (int trial = 0; trial < 2000; ++trial) {
    UpdateQueue q;
    GrantQuota every, folded;  // The actor reading all / what was written.
    bool any_finished = false, folded_finished = false;
    int64_t version = 0;
    const int n = 1 + static_cast<int>(rng.UniformInt(40));
    auto write_one = [&] {
      q.WriteDone();
      if (const proto::PolicyUpdate* u = q.StartWrite()) {
        folded.Apply(u->run_id(), u->policy().version(), u->grant_steps());
        folded_finished = folded_finished || u->finished();
      }
    };
    for (int i = 0; i < n; ++i) {
      version += static_cast<int64_t>(rng.UniformInt(3)) == 0 ? 1 : 0;
      const int64_t grant = rng.UniformInt(5) == 0
                                ? -1
                                : static_cast<int64_t>(rng.UniformInt(500));
      proto::PolicyUpdate u = Update(version, grant);
      u.set_finished(i == n - 1 && rng.UniformInt(2) == 0);
      every.Apply(u.run_id(), version, grant);
      any_finished = any_finished || u.finished();
      q.Push(u);
      if (!q.writing()) write_one();            // What Send does.
      if (rng.UniformInt(4) == 0) write_one();  // A write completes.
    }
    while (q.writing() || q.waiting()) write_one();
    ASSERT_EQ(folded.version(), every.version()) << "trial " << trial;
    ASSERT_EQ(folded.owed(), every.owed()) << "trial " << trial;
    ASSERT_EQ(folded_finished, any_finished) << "trial " << trial;
  }
}

}  // namespace
}  // namespace shrinkrl
