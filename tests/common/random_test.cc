#include "common/random.h"

#include <cmath>

#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

TEST(RngTest, SameSeedGivesSameStream) {
  Rng a(42), b(42);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.Next(), b.Next());
}

TEST(RngTest, SerializeRoundTripContinuesTheStreamExactly) {
  Rng a(7);
  a.Normal();  // Leaves a cached spare value, which must survive.
  Rng b(0);
  ASSERT_TRUE(b.Deserialize(a.Serialize()).ok());
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a.Normal(), b.Normal());
}

TEST(RngTest, ProtoRoundTripContinuesTheStreamExactly) {
  Rng a(7);
  a.Normal();
  Rng b(0);
  ASSERT_TRUE(b.FromProto(a.ToProto()).ok());
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a.Normal(), b.Normal());
  proto::RngState short_state = a.ToProto();
  short_state.mutable_words()->RemoveLast();
  EXPECT_FALSE(b.FromProto(short_state).ok());
}

TEST(RngTest, DeserializeRejectsWrongSize) {
  Rng a(1);
  EXPECT_FALSE(a.Deserialize("short").ok());
}

TEST(RngTest, NormalHasUnitMomentsOnManyDraws) {
  Rng rng(3);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = rng.Normal();
    sum += x;
    sum2 += x * x;
  }
  // 5 standard errors of the mean (1/sqrt(n)) and of the variance.
  EXPECT_NEAR(sum / n, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(sum2 / n, 1.0, 5.0 * std::sqrt(2.0 / n));
}

TEST(RngTest, ForkedStreamsDifferFromEachOtherAndTheParent) {
  Rng parent(5);
  Rng a = parent.Fork(0), b = parent.Fork(1);
  EXPECT_NE(a.Next(), b.Next());
  EXPECT_NE(Rng(5).Fork(0).Next(), Rng(5).Next());
}

TEST(RngTest, UniformIntStaysInRange) {
  Rng rng(9);
  for (int i = 0; i < 1000; ++i) EXPECT_LT(rng.UniformInt(7), 7u);
}

}  // namespace
}  // namespace shrinkrl
