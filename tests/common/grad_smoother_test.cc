#include "common/grad_smoother.h"

#include <cstring>
#include <string>

#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

Eigen::VectorXd Vec(std::initializer_list<double> values) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double value : values) v[i++] = value;
  return v;
}

TEST(GradientSmootherTest, IsEmptyUntilTheFirstAdd) {
  GradientSmoother smoother(2);
  EXPECT_TRUE(smoother.empty());
  EXPECT_EQ(smoother.count(), 0);
  smoother.Add(Vec({1, 2}), 0.5);
  EXPECT_FALSE(smoother.empty());
  EXPECT_EQ(smoother.count(), 1);
}

TEST(GradientSmootherTest, FirstEntryIsTheTargetWhateverTheDecay) {
  GradientSmoother smoother(2);
  smoother.Add(Vec({3, -4}), 0.1);
  EXPECT_EQ(smoother.Target(), Vec({3, -4}));
  EXPECT_EQ(smoother.weight_sum(), 1.0);
}

TEST(GradientSmootherTest, NewestEntryIsWeightedMost) {
  // Three entries with decay 0.5: weights 0.25 (oldest), 0.5, 1 (newest); the
  // target sits closer to the newest gradient than to the oldest.
  GradientSmoother smoother(1);
  smoother.Add(Vec({0}), 0.5);
  smoother.Add(Vec({5}), 0.5);
  smoother.Add(Vec({10}), 0.5);
  EXPECT_EQ(smoother.newest_weight(), 1.0);
  EXPECT_EQ(smoother.oldest_weight(), 0.25);
  EXPECT_LT(smoother.oldest_weight(), smoother.newest_weight());
  // (0.25·0 + 0.5·5 + 1·10)/1.75 = 12.5/1.75 = 50/7 ≈ 7.14 > 5.
  EXPECT_GT(smoother.Target()[0], 5.0);
}

TEST(GradientSmootherTest, TargetIsHandComputedWeightedMeanOfThreeEntries) {
  // g1 = (1, 0), g2 = (0, 2), g3 = (3, 3), decay 0.5 each time:
  // weights 0.25, 0.5, 1 (sum 1.75); numerator (0.25 + 0 + 3, 0 + 1 + 3) =
  // (3.25, 4); target (3.25/1.75, 4/1.75) = (13/7, 16/7).
  GradientSmoother smoother(2);
  smoother.Add(Vec({1, 0}), 0.5);
  smoother.Add(Vec({0, 2}), 0.5);
  smoother.Add(Vec({3, 3}), 0.5);
  const Eigen::VectorXd t = smoother.Target();
  EXPECT_DOUBLE_EQ(t[0], 13.0 / 7.0);
  EXPECT_DOUBLE_EQ(t[1], 16.0 / 7.0);
  EXPECT_DOUBLE_EQ(smoother.weight_sum(), 1.75);
}

TEST(GradientSmootherTest, EachDecayMultipliesEveryExistingWeight) {
  // Decays 0.9 then 0.8: g1's weight 0.9·0.8 = 0.72, g2's 0.8, g3's 1;
  // sum 2.52. With g = (1), (2), (4): (0.72 + 1.6 + 4)/2.52 = 6.32/2.52.
  GradientSmoother smoother(1);
  smoother.Add(Vec({1}), 0.3);  // No effect: nothing to decay yet.
  smoother.Add(Vec({2}), 0.9);
  smoother.Add(Vec({4}), 0.8);
  EXPECT_DOUBLE_EQ(smoother.oldest_weight(), 0.72);
  EXPECT_DOUBLE_EQ(smoother.weight_sum(), 2.52);
  EXPECT_DOUBLE_EQ(smoother.Target()[0], 6.32 / 2.52);
}

TEST(GradientSmootherTest, PerBatchDecayRhoToTheMEqualsMInnerDecays) {
  // `batch` history passes ρ^M once; that must weigh an old entry exactly
  // as M steps of ρ would.
  const double rho = 0.98;
  const int m = 30;
  GradientSmoother smoother(1);
  smoother.Add(Vec({1}), 1.0);
  smoother.Add(Vec({0}), std::pow(rho, m));
  // (ρ^M·1 + 1·0)/(ρ^M + 1)
  const double w = std::pow(rho, m);
  EXPECT_DOUBLE_EQ(smoother.Target()[0], w / (w + 1.0));
  EXPECT_DOUBLE_EQ(smoother.oldest_weight(), w);
}

TEST(GradientSmootherTest, ZeroDecayForgetsTheHistory) {
  GradientSmoother smoother(2);
  smoother.Add(Vec({100, 100}), 1.0);
  smoother.Add(Vec({1, 2}), 0.0);
  EXPECT_EQ(smoother.Target(), Vec({1, 2}));
  EXPECT_EQ(smoother.oldest_weight(), 0.0);
}

TEST(GradientSmootherTest, ClearEmptiesTheSmoother) {
  GradientSmoother smoother(2);
  smoother.Add(Vec({1, 2}), 1.0);
  smoother.Clear();
  EXPECT_TRUE(smoother.empty());
  smoother.Add(Vec({5, 6}), 0.5);
  EXPECT_EQ(smoother.Target(), Vec({5, 6}));
}

GradientSmoother SmootherWithHistory() {
  GradientSmoother smoother(3);
  smoother.Add(Vec({0.1, -1.0 / 3.0, 7e-9}), 0.98);
  smoother.Add(Vec({2.0 / 3.0, 1e6, -0.7}), 0.98);
  smoother.Add(Vec({-1.1, 0.3, 1.0 / 7.0}), 0.5454);
  return smoother;
}

TEST(GradientSmootherTest, SerializeRoundTripIsBitExact) {
  GradientSmoother original = SmootherWithHistory();
  GradientSmoother restored(3);
  ASSERT_TRUE(restored.Deserialize(original.Serialize()).ok());
  EXPECT_EQ(restored.Serialize(), original.Serialize());
  EXPECT_EQ(restored.count(), original.count());
  EXPECT_EQ(restored.Target(), original.Target());  // Exact comparison.
  // And both continue identically.
  original.Add(Vec({1, 2, 3}), 0.7);
  restored.Add(Vec({1, 2, 3}), 0.7);
  EXPECT_EQ(restored.Target(), original.Target());
  EXPECT_EQ(restored.oldest_weight(), original.oldest_weight());
}

TEST(GradientSmootherTest, SerializeRoundTripKeepsAnEmptySmootherEmpty) {
  GradientSmoother restored(3);
  restored.Add(Vec({1, 2, 3}), 1.0);
  ASSERT_TRUE(restored.Deserialize(GradientSmoother(3).Serialize()).ok());
  EXPECT_TRUE(restored.empty());
}

TEST(GradientSmootherTest, DeserializeRejectsTruncatedState) {
  const std::string bytes = SmootherWithHistory().Serialize();
  GradientSmoother restored(3);
  EXPECT_FALSE(restored.Deserialize(bytes.substr(0, bytes.size() - 1)).ok());
  EXPECT_FALSE(restored.Deserialize("").ok());
  EXPECT_TRUE(restored.empty());  // Unchanged by the failed attempts.
}

TEST(GradientSmootherTest, DeserializeRejectsStateOfAnotherDim) {
  GradientSmoother restored(4);
  const absl::Status status =
      restored.Deserialize(SmootherWithHistory().Serialize());
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("dim 4"), std::string_view::npos)
      << status.message();
}

TEST(GradientSmootherTest, DeserializeRejectsCorruptTagAndWeights) {
  const std::string good = SmootherWithHistory().Serialize();
  GradientSmoother restored(3);
  restored.Add(Vec({9, 9, 9}), 1.0);

  std::string bad_tag = good;
  bad_tag[0] ^= 0x55;
  EXPECT_FALSE(restored.Deserialize(bad_tag).ok());

  // The weight sum sits after three 8-byte words; 0.5 < 1 is impossible for
  // a non-empty smoother (the newest entry alone weighs 1).
  std::string bad_sum = good;
  const double half = 0.5;
  std::memcpy(bad_sum.data() + 24, &half, sizeof(half));
  EXPECT_FALSE(restored.Deserialize(bad_sum).ok());

  EXPECT_EQ(restored.count(), 1);  // Still the state before the attempts.
  EXPECT_EQ(restored.Target(), Vec({9, 9, 9}));
}

// The message form (checkpoints since ccfa45b) continues exactly and is
// checked as the bytes are: another dim or impossible weights are refused
// and leave the smoother as it was.
TEST(GradientSmootherTest, ProtoRoundTripIsExactAndCheckedLikeTheBytes) {
  GradientSmoother original = SmootherWithHistory();
  GradientSmoother restored(3);
  ASSERT_TRUE(restored.FromProto(original.ToProto()).ok());
  EXPECT_EQ(restored.Serialize(), original.Serialize());
  proto::SmootherState bad = original.ToProto();
  bad.set_weight_sum(0.5);
  EXPECT_FALSE(restored.FromProto(bad).ok());
  GradientSmoother other(4);
  EXPECT_FALSE(other.FromProto(original.ToProto()).ok());
  EXPECT_EQ(restored.Target(), original.Target());
}

}  // namespace
}  // namespace shrinkrl
