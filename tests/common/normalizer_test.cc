#include "common/normalizer.h"

#include <vector>

#include "common/random.h"
#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

std::vector<double> RandomRows(int n, int d, Rng& rng) {
  std::vector<double> rows(n * d);
  for (int i = 0; i < n * d; ++i) rows[i] = 3.0 * rng.Normal() + (i % d);
  return rows;
}

TEST(RunningNormalizerTest, MergeEqualsStatisticsOfConcatenatedData) {
  Rng rng(1);
  const std::vector<double> a = RandomRows(37, 3, rng);
  const std::vector<double> b = RandomRows(5, 3, rng);
  RunningNormalizer left(3), right(3), all(3);
  left.Update(a);
  right.Update(b);
  left.Merge(right);
  std::vector<double> ab = a;
  ab.insert(ab.end(), b.begin(), b.end());
  all.Update(ab);
  EXPECT_EQ(left.count(), all.count());
  EXPECT_LT((left.mean() - all.mean()).norm(), 1e-12);
  EXPECT_LT((left.variance() - all.variance()).norm(), 1e-12);
}

TEST(RunningNormalizerTest, MatchesDirectMeanAndPopulationVariance) {
  RunningNormalizer n(1);
  const std::vector<double> x = {1.0, 2.0, 4.0, 7.0};
  n.Update(x);
  EXPECT_DOUBLE_EQ(n.mean()(0), 3.5);
  // Population variance: ((2.5)^2 + 1.5^2 + 0.5^2 + 3.5^2) / 4 = 5.25.
  EXPECT_DOUBLE_EQ(n.variance()(0), 5.25);
}

TEST(RunningNormalizerTest, NormalizeStandardizesAndClips) {
  RunningNormalizer n(1, /*clip=*/2.0, /*epsilon=*/0.0);
  const std::vector<double> x = {-1.0, 1.0};  // mean 0, variance 1.
  n.Update(x);
  std::vector<float> v = {0.5f, 5.0f, -7.0f};
  n.Normalize<float>(v);
  EXPECT_FLOAT_EQ(v[0], 0.5f);
  EXPECT_FLOAT_EQ(v[1], 2.0f);
  EXPECT_FLOAT_EQ(v[2], -2.0f);
}

TEST(RunningNormalizerTest, ProtoRoundTripIsExactAndWrongDimensionFails) {
  Rng rng(2);
  RunningNormalizer n(4);
  n.Update(RandomRows(10, 4, rng));
  RunningNormalizer m(4);
  ASSERT_TRUE(m.FromProto(n.ToProto()).ok());
  EXPECT_EQ(m.mean(), n.mean());
  EXPECT_EQ(m.variance(), n.variance());
  RunningNormalizer wrong(3);
  const absl::Status status = wrong.FromProto(n.ToProto());
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace shrinkrl

namespace shrinkrl {
namespace {

TEST(RunningNormalizerTest, NormalizeIsTheIdentityBeforeAnyData) {
  RunningNormalizer n(2, /*clip=*/1.0);
  std::vector<double> v = {50.0, -3.0};
  n.Normalize<double>(v);
  EXPECT_EQ(v, (std::vector<double>{50.0, -3.0}));
}

}  // namespace
}  // namespace shrinkrl
