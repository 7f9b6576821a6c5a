// actor/grant_quota.h: what an actor collects under the learner's grants,
// without a stream.
#include "actor/grant_quota.h"

#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

TEST(GrantQuotaTest, GrantsOfOneVersionAddUpAndANewVersionReplacesThem) {
  GrantQuota q;
  EXPECT_TRUE(q.Apply("run", 0, 0)) << "the first version";
  EXPECT_EQ(q.NextRoundPerEnv(1, 128), 0) << "grant 0: wait";
  EXPECT_FALSE(q.Apply("run", 0, 500));
  EXPECT_FALSE(q.Apply("run", 0, 250)) << "another actor left";
  EXPECT_EQ(q.owed(), 750);
  q.Collected(700);
  EXPECT_EQ(q.owed(), 50);
  EXPECT_TRUE(q.Apply("run", 1, 400));
  EXPECT_EQ(q.version(), 1);
  EXPECT_EQ(q.owed(), 400) << "nothing of version 0 carries over";
}

TEST(GrantQuotaTest, ARoundIsAtMostTheCapInWholeStepsOfEveryEnvironment) {
  GrantQuota q;
  q.Apply("run", 0, 1001);
  EXPECT_EQ(q.NextRoundPerEnv(4, 128), 251) << "ceil(1001 / 4)";
  q.Collected(4 * 251);
  EXPECT_EQ(q.owed(), 0) << "a round may pass the grant; nothing goes negative";
  EXPECT_EQ(q.NextRoundPerEnv(4, 128), 0);
  q.Apply("run", 1, 100'000);
  EXPECT_EQ(q.NextRoundPerEnv(1, 128), GrantQuota::kMaxStepsPerRound);
}

TEST(GrantQuotaTest, AnUnboundedGrantStaysUnboundedAndStepsChunkLengths) {
  GrantQuota q;
  q.Apply("run", 0, -1);
  q.Apply("run", 0, 300);
  q.Collected(1000);
  EXPECT_EQ(q.owed(), -1);
  EXPECT_EQ(q.NextRoundPerEnv(2, 64), 64);
}

TEST(GrantQuotaTest, ANewSessionOwesNothingAndItsFirstUpdateIsFresh) {
  GrantQuota q;
  q.Apply("run", 3, 500);
  q.NewSession();
  EXPECT_EQ(q.owed(), 0);
  EXPECT_EQ(q.run_id(), "run") << "kept for the push stream's header";
  EXPECT_TRUE(q.Apply("run", 3, 0)) << "the same version, a new stream";
  EXPECT_FALSE(q.Apply("run", 3, 200));
  EXPECT_EQ(q.owed(), 200);
  EXPECT_TRUE(q.Apply("restarted", 3, 100)) << "another run, same version";
}

}  // namespace
}  // namespace shrinkrl
