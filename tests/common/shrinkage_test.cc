#include "common/shrinkage.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "common/random.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;

Eigen::VectorXd Vec(std::initializer_list<double> values) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double value : values) v[i++] = value;
  return v;
}

ShrinkageOptions WithConstant(JsConstant constant) {
  ShrinkageOptions options;
  options.constant = constant;
  return options;
}

// The p = 4 case every hand-computed test uses:
//   t = (1, 1, 1, 1), x = (2, 3, 4, 5), so x − t = (1, 2, 3, 4);
//   q = (1, 1, 4, 4): Σq = 10, max q = 4, p̃ = 10/4 = 2.5;
//   ℓ = 1/1 + 4/1 + 9/4 + 16/4 = 11.25;  ‖x − t‖² = 1 + 4 + 9 + 16 = 30.
// (The floor 1e-8·mean q = 2.5e-8 touches none of the q.)
struct SmallCase {
  Eigen::VectorXd x = Vec({2, 3, 4, 5});
  Eigen::VectorXd t = Vec({1, 1, 1, 1});
  Eigen::VectorXd q = Vec({1, 1, 4, 4});
};

void ExpectCombinedIs(const ShrinkageResult& r, const SmallCase& s,
                      double alpha) {
  const Eigen::VectorXd expected = s.t + alpha * (s.x - s.t);
  ASSERT_EQ(r.combined.size(), expected.size());
  for (Eigen::Index i = 0; i < expected.size(); ++i) {
    EXPECT_NEAR(r.combined[i], expected[i], 1e-12) << "coordinate " << i;
  }
}

TEST(ParseJsConstantTest, AcceptsTheFourNames) {
  EXPECT_EQ(*ParseJsConstant("whitened"), JsConstant::kWhitened);
  EXPECT_EQ(*ParseJsConstant("bock"), JsConstant::kBock);
  EXPECT_EQ(*ParseJsConstant("euclid"), JsConstant::kEuclid);
  EXPECT_EQ(*ParseJsConstant("calibrated"), JsConstant::kCalibrated);
  for (JsConstant c : {JsConstant::kWhitened, JsConstant::kBock,
                       JsConstant::kEuclid, JsConstant::kCalibrated}) {
    EXPECT_EQ(*ParseJsConstant(JsConstantName(c)), c);
  }
}

TEST(ParseJsConstantTest, RejectsUnknownNameAndListsTheChoices) {
  const auto parsed = ParseJsConstant("paper");
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(parsed.status().message(), HasSubstr("'paper'"));
  EXPECT_THAT(parsed.status().message(),
              HasSubstr("whitened, bock, euclid, calibrated"));
}

TEST(JamesSteinShrinkTest, WhitenedMatchesHandComputedSmallCase) {
  // c = p − 2 = 2; α⁺ = 1 − 2/11.25 = 37/45 ≈ 0.8222.
  // α0: E ℓ = p·15/13 = 60/13, so α0 = 1 − 2·13/60 = 17/30 ≈ 0.5667.
  // ‖combined − x‖ = (1 − α)·√30 = (8/45)·√30; ‖x‖ = √54.
  const SmallCase s;
  const ShrinkageResult r =
      JamesSteinShrink(s.x, s.t, s.q, WithConstant(JsConstant::kWhitened));
  EXPECT_EQ(r.p, 4);
  EXPECT_NEAR(r.ell, 11.25, 1e-12);
  EXPECT_NEAR(r.p_tilde, 2.5, 1e-12);
  EXPECT_NEAR(r.c, 2.0, 1e-12);
  EXPECT_NEAR(r.alpha, 37.0 / 45.0, 1e-12);
  EXPECT_NEAR(r.alpha0, 17.0 / 30.0, 1e-12);
  EXPECT_NEAR(r.distance, std::sqrt(30.0), 1e-12);
  EXPECT_NEAR(r.relative_change, (8.0 / 45.0) * std::sqrt(30.0 / 54.0), 1e-12);
  EXPECT_FALSE(r.clamped_low);
  EXPECT_FALSE(r.clamped_high);
  ExpectCombinedIs(r, s, 37.0 / 45.0);
}

TEST(JamesSteinShrinkTest, BockMatchesHandComputedSmallCase) {
  // c = p̃ − 2 = 0.5; α⁺ = 1 − 0.5/11.25 = 43/45 ≈ 0.9556.
  // α0 = 1 − 0.5·13/60 = 1 − 6.5/60 = 107/120 ≈ 0.8917.
  const SmallCase s;
  const ShrinkageResult r =
      JamesSteinShrink(s.x, s.t, s.q, WithConstant(JsConstant::kBock));
  EXPECT_NEAR(r.c, 0.5, 1e-12);
  EXPECT_NEAR(r.alpha, 43.0 / 45.0, 1e-12);
  EXPECT_NEAR(r.alpha0, 107.0 / 120.0, 1e-12);
  ExpectCombinedIs(r, s, 43.0 / 45.0);
}

TEST(JamesSteinShrinkTest, EuclidMatchesHandComputedSmallCase) {
  // c = Σq − 2 max q = 10 − 8 = 2 (Euclidean units); α⁺ = 1 − 2/30 = 14/15.
  // α0: E‖x − t‖² = Σq = 10 for an exact target, so α0 = 1 − 2/10 = 0.8.
  // ℓ is still reported in whitened units: 11.25.
  const SmallCase s;
  const ShrinkageResult r =
      JamesSteinShrink(s.x, s.t, s.q, WithConstant(JsConstant::kEuclid));
  EXPECT_NEAR(r.c, 2.0, 1e-12);
  EXPECT_NEAR(r.alpha, 14.0 / 15.0, 1e-12);
  EXPECT_NEAR(r.alpha0, 0.8, 1e-12);
  EXPECT_NEAR(r.ell, 11.25, 1e-12);
  ExpectCombinedIs(r, s, 14.0 / 15.0);
}

// calibrated: c = c_scale·(ℓ̂_null/p)·(p − 2). SmallCase: p = 4, ℓ = 11.25;
// with ℓ̂_null/p = 1.2 and scale 1.25, c = 1.25·1.2·2 = 3, α⁺ = 1 − 3/11.25;
// α₀ compares c with p(K−1)/(K−3) = 4·15/13 as for whitened: 1 − 0.65.
TEST(JamesSteinShrinkTest, CalibratedScalesTheWhitenedConstantByTheNull) {
  const SmallCase s;
  ShrinkageOptions options = WithConstant(JsConstant::kCalibrated);
  options.c_scale = 1.25;
  options.null_ell_over_p = 1.2;
  const ShrinkageResult r = JamesSteinShrink(s.x, s.t, s.q, options);
  EXPECT_NEAR(r.c, 3.0, 1e-12);
  EXPECT_NEAR(r.alpha, 1.0 - 3.0 / 11.25, 1e-12);
  EXPECT_NEAR(r.alpha0, 0.35, 1e-12);
  ExpectCombinedIs(r, s, 1.0 - 3.0 / 11.25);
  // A null ratio of 1 is the whitened constant.
  options.null_ell_over_p = 1.0;
  ShrinkageOptions whitened = WithConstant(JsConstant::kWhitened);
  whitened.c_scale = 1.25;
  EXPECT_EQ(JamesSteinShrink(s.x, s.t, s.q, options).c,
            JamesSteinShrink(s.x, s.t, s.q, whitened).c);
}

// Blockwise, every block uses the whole vector's null ratio with its own
// p_b: blocks of 10 and 30 with ratio 1.2 give c = 1.2·8 + 1.2·28.
TEST(BlockwiseShrinkTest, CalibratedUsesTheWholeNullRatioPerBlock) {
  const int p = 40;
  Rng rng(23);
  Eigen::VectorXd x(p), t(p), q = Eigen::VectorXd::Ones(p);
  for (int i = 0; i < p; ++i) {
    x(i) = rng.Normal();
    t(i) = x(i) + rng.Normal();
  }
  ShrinkageOptions options = WithConstant(JsConstant::kCalibrated);
  options.null_ell_over_p = 1.2;
  const BlockwiseShrinkageResult r =
      BlockwiseJamesSteinShrink(x, t, q, {{0, 10}, {10, 30}}, options);
  ASSERT_EQ(r.blocks.size(), 2u);
  EXPECT_NEAR(r.blocks[0].c, 1.2 * 8, 1e-12);
  EXPECT_NEAR(r.blocks[1].c, 1.2 * 28, 1e-12);
  EXPECT_NEAR(r.c, 1.2 * 36, 1e-12);
}

// SubBatchMoments is the learner's Q̂: gradients (1, 2), (3, 2), (5, 8):
// mean (3, 4); sample variances (4, 12) (K − 1 = 2 denominator), so Q̂ =
// (4/3, 4). One gradient has Q̂ = 0.
TEST(SubBatchMomentsTest, MeanAndVarianceOfTheMeanByHand) {
  SubBatchMoments m(2);
  m.Add(Vec({1, 2}));
  EXPECT_EQ(m.VarianceOfMean(), Eigen::VectorXd::Zero(2));
  m.Add(Vec({3, 2}));
  m.Add(Vec({5, 8}));
  EXPECT_EQ(m.count(), 3);
  EXPECT_NEAR(m.Mean()[0], 3.0, 1e-12);
  EXPECT_NEAR(m.Mean()[1], 4.0, 1e-12);
  EXPECT_NEAR(m.VarianceOfMean()[0], 4.0 / 3.0, 1e-12);
  EXPECT_NEAR(m.VarianceOfMean()[1], 4.0, 1e-12);
}

// Halves A = {(0, 0), (2, 2)} and B = {(4, 1), (6, 3)}: g_A = (1, 1), g_B =
// (5, 2); each half's sample variance (1 denominator) is (2, 2), so q̂_A =
// q̂_B = (1, 1) and ℓ̂_null = (−4)²/2 + (−1)²/2 = 8.5.
TEST(CrossFittedNullEllTest, MatchesHandComputedSmallCase) {
  SubBatchMoments a(2), b(2);
  a.Add(Vec({0, 0}));
  a.Add(Vec({2, 2}));
  b.Add(Vec({4, 1}));
  b.Add(Vec({6, 3}));
  EXPECT_NEAR(CrossFittedNullEll(a, b).value(), 8.5, 1e-12);
}

TEST(CrossFittedNullEllTest, NeedsTwoGradientsPerHalf) {
  SubBatchMoments a(2), b(2);
  a.Add(Vec({0, 0}));
  a.Add(Vec({2, 2}));
  b.Add(Vec({4, 1}));
  EXPECT_FALSE(CrossFittedNullEll(a, b).has_value());
}

// Zero variance in both halves (the floor is 0 too): equal means give 0,
// differing ones +∞, as JamesSteinShrink's ℓ.
TEST(CrossFittedNullEllTest, ZeroVarianceGivesZeroOrInfinity) {
  SubBatchMoments a(1), b(1), c(1);
  for (int i = 0; i < 2; ++i) {
    a.Add(Vec({1}));
    b.Add(Vec({1}));
    c.Add(Vec({2}));
  }
  EXPECT_EQ(CrossFittedNullEll(a, b).value(), 0.0);
  EXPECT_TRUE(std::isinf(CrossFittedNullEll(a, c).value()));
}

TEST(JamesSteinShrinkTest, CScaleMultipliesTheConstant) {
  // whitened, c_scale 0.5: c = 1, α⁺ = 1 − 1/11.25 = 41/45.
  const SmallCase s;
  ShrinkageOptions options;
  options.c_scale = 0.5;
  const ShrinkageResult r = JamesSteinShrink(s.x, s.t, s.q, options);
  EXPECT_NEAR(r.c, 1.0, 1e-12);
  EXPECT_NEAR(r.alpha, 41.0 / 45.0, 1e-12);
}

TEST(JamesSteinShrinkTest, Alpha0WithExactQHasNoStudentFactor) {
  // num_subbatches = 0 (Q known): E ℓ = p = 4, α0 = 1 − 2/4 = 0.5.
  const SmallCase s;
  ShrinkageOptions options;
  options.num_subbatches = 0;
  EXPECT_NEAR(JamesSteinShrink(s.x, s.t, s.q, options).alpha0, 0.5, 1e-12);
}

TEST(JamesSteinShrinkTest, AlphaIsZeroWhenTargetEqualsX) {
  const SmallCase s;
  for (JsConstant c :
       {JsConstant::kWhitened, JsConstant::kBock, JsConstant::kEuclid}) {
    const ShrinkageResult r = JamesSteinShrink(s.x, s.x, s.q, WithConstant(c));
    EXPECT_EQ(r.ell, 0.0);
    EXPECT_EQ(r.alpha, 0.0) << JsConstantName(c);
    EXPECT_TRUE(r.clamped_low);
    EXPECT_EQ(r.combined, s.x);
    EXPECT_EQ(r.relative_change, 0.0);
  }
}

TEST(JamesSteinShrinkTest, AlphaClampsAtZeroWhenEllIsBelowC) {
  // x − t = 0.1·(1, 1, 1, 1), q = 1: ℓ = 0.04 < c = 2, so 1 − c/ℓ = −49 → 0.
  const Eigen::VectorXd t = Vec({1, 2, 3, 4});
  const Eigen::VectorXd x = t + Eigen::VectorXd::Constant(4, 0.1);
  const ShrinkageResult r = JamesSteinShrink(
      x, t, Eigen::VectorXd::Ones(4), WithConstant(JsConstant::kWhitened));
  EXPECT_NEAR(r.ell, 0.04, 1e-12);
  EXPECT_EQ(r.alpha, 0.0);
  EXPECT_TRUE(r.clamped_low);
  EXPECT_EQ(r.combined, t);
}

TEST(JamesSteinShrinkTest, AlphaApproachesOneAsTargetMovesFar) {
  const SmallCase s;
  for (JsConstant c :
       {JsConstant::kWhitened, JsConstant::kBock, JsConstant::kEuclid}) {
    double previous = -1.0;
    for (double scale : {1.0, 10.0, 100.0, 1e4}) {
      const Eigen::VectorXd t = s.x + scale * Vec({1, -1, 2, 0.5});
      const double alpha = JamesSteinShrink(s.x, t, s.q, WithConstant(c)).alpha;
      EXPECT_GT(alpha, previous) << JsConstantName(c) << " scale " << scale;
      previous = alpha;
    }
    EXPECT_GT(previous, 1.0 - 1e-6) << JsConstantName(c);
  }
}

TEST(JamesSteinShrinkTest, BockKeepsXWhenPTildeIsAtMostTwo) {
  // One variance dominates: p̃ = 100.03/100 ≈ 1.0003, so c < 0 and α⁺ = 1
  // however close the target is.
  const Eigen::VectorXd q = Vec({100, 0.01, 0.01, 0.01});
  const Eigen::VectorXd x = Vec({1, 2, 3, 4});
  const Eigen::VectorXd t = x + Eigen::VectorXd::Constant(4, 1e-3);
  const ShrinkageResult r =
      JamesSteinShrink(x, t, q, WithConstant(JsConstant::kBock));
  EXPECT_NEAR(r.p_tilde, 1.0003, 1e-12);
  EXPECT_LT(r.c, 0.0);
  EXPECT_EQ(r.alpha, 1.0);
  EXPECT_TRUE(r.clamped_high);
  EXPECT_EQ(r.combined, x);
}

TEST(JamesSteinShrinkTest, AlphaNeverLeavesUnitIntervalOnRandomCases) {
  // Random sizes (p = 1 and 2 give c <= 0 for whitened), variance spreads up
  // to 1e8 (p̃ often <= 2), targets near and far.
  Rng rng(20240601);
  int with_small_p_tilde = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int p = 1 + static_cast<int>(rng.UniformInt(30));
    Eigen::VectorXd x(p), t(p), q(p);
    const double spread = rng.Uniform(0.0, 8.0);
    const double distance = std::pow(10.0, rng.Uniform(-4.0, 4.0));
    for (int i = 0; i < p; ++i) {
      q[i] = std::pow(10.0, rng.Uniform(0.0, spread));
      x[i] = rng.Normal() * std::sqrt(q[i]);
      t[i] = x[i] + distance * rng.Normal() * std::sqrt(q[i]);
    }
    for (JsConstant c :
         {JsConstant::kWhitened, JsConstant::kBock, JsConstant::kEuclid}) {
      ShrinkageOptions options = WithConstant(c);
      options.c_scale = rng.Uniform(0.0, 2.0);
      const ShrinkageResult r = JamesSteinShrink(x, t, q, options);
      if (c == JsConstant::kBock && r.p_tilde <= 2.0) ++with_small_p_tilde;
      ASSERT_GE(r.alpha, 0.0) << "trial " << trial;
      ASSERT_LE(r.alpha, 1.0) << "trial " << trial;
      ASSERT_GE(r.alpha0, 0.0) << "trial " << trial;
      ASSERT_LE(r.alpha0, 1.0) << "trial " << trial;
    }
  }
  EXPECT_GT(with_small_p_tilde, 10);  // The p̃ <= 2 branch was exercised.
}

TEST(JamesSteinShrinkTest, VarianceFloorIsRelativeToMeanVariance) {
  // q = (0, 1, 1, 2), mean 1, floor 0.1 → q = (0.1, 1, 1, 2);
  // x − t = (1, 1, 1, 2): ℓ = 1/0.1 + 1 + 1 + 4/2 = 14; p̃ = 4.1/2 = 2.05.
  ShrinkageOptions options;
  options.relative_variance_floor = 0.1;
  const ShrinkageResult r = JamesSteinShrink(
      Vec({1, 1, 1, 2}), Eigen::VectorXd::Zero(4), Vec({0, 1, 1, 2}), options);
  EXPECT_NEAR(r.ell, 14.0, 1e-12);
  EXPECT_NEAR(r.p_tilde, 2.05, 1e-12);
}

TEST(JamesSteinShrinkTest, ZeroVarianceEverywhereKeepsX) {
  // A deterministic x (every q̂ = 0, so the floor is 0 too) that disagrees
  // with the target: ℓ = ∞ and the target gets no weight.
  const Eigen::VectorXd x = Vec({1, 2, 3, 4});
  const ShrinkageResult r =
      JamesSteinShrink(x, Eigen::VectorXd::Zero(4), Eigen::VectorXd::Zero(4),
                       ShrinkageOptions());
  EXPECT_TRUE(std::isinf(r.ell));
  EXPECT_EQ(r.alpha, 1.0);
  EXPECT_EQ(r.combined, x);
}

TEST(FixedAlphaCombineTest, MatchesHandComputedCombination) {
  // t + 0.25·(x − t) with x = (4, 0), t = (0, 8): (1, 6).
  const Eigen::VectorXd r = FixedAlphaCombine(Vec({4, 0}), Vec({0, 8}), 0.25);
  EXPECT_DOUBLE_EQ(r[0], 1.0);
  EXPECT_DOUBLE_EQ(r[1], 6.0);
}

TEST(JamesSteinAlphaTest, PlainFormIsUnclippedAndPositivePartIsClipped) {
  EXPECT_DOUBLE_EQ(JamesSteinAlpha(1.0, 4.0, /*positive_part=*/false), -3.0);
  EXPECT_EQ(JamesSteinAlpha(1.0, 4.0, /*positive_part=*/true), 0.0);
  EXPECT_DOUBLE_EQ(JamesSteinAlpha(8.0, 4.0, /*positive_part=*/false), 0.5);
  EXPECT_DOUBLE_EQ(JamesSteinAlpha(8.0, 4.0, /*positive_part=*/true), 0.5);
  EXPECT_EQ(JamesSteinAlpha(8.0, -1.0, /*positive_part=*/true), 1.0);
}

// Known mean θ, known diagonal Q (p = 50, variances log-uniform on
// [0.1, 10]), a fixed target off θ by 0.5 standard deviations per
// coordinate, 2000 draws x ~ N(θ, Q).
TEST(JamesSteinShrinkTest, MonteCarloWhitenedRiskMatchesSteinClosedForm) {
  constexpr int kP = 50, kDraws = 2000;
  Rng rng(11);
  Eigen::VectorXd theta(kP), q(kP), target(kP);
  for (int i = 0; i < kP; ++i) {
    theta[i] = rng.Uniform(-1.0, 1.0);
    q[i] = std::pow(10.0, rng.Uniform(-1.0, 1.0));
    target[i] = theta[i] + 0.5 * std::sqrt(q[i]);
  }
  ShrinkageOptions options;  // whitened, c = p − 2
  options.num_subbatches = 0;
  auto whitened_loss = [&](const Eigen::VectorXd& estimate) {
    return ((estimate - theta).array().square() / q.array()).sum();
  };
  // Stein's identity: E loss(JS) = p − (p−2)² E[1/ℓ] for any fixed target,
  // so d = loss − (p − (p−2)²/ℓ) has mean 0. The closed form and the loss
  // come from the same draws, so the paired d gives the standard error.
  double sum_d = 0, sum_d2 = 0, loss_js = 0, loss_js_plus = 0, loss_x = 0;
  for (int draw = 0; draw < kDraws; ++draw) {
    Eigen::VectorXd x(kP);
    for (int i = 0; i < kP; ++i)
      x[i] = theta[i] + std::sqrt(q[i]) * rng.Normal();
    const ShrinkageResult r = JamesSteinShrink(x, target, q, options);
    ASSERT_DOUBLE_EQ(r.c, kP - 2.0);
    const double alpha = JamesSteinAlpha(r.ell, r.c, /*positive_part=*/false);
    const double loss = whitened_loss(FixedAlphaCombine(x, target, alpha));
    const double d = loss - (kP - (kP - 2.0) * (kP - 2.0) / r.ell);
    sum_d += d;
    sum_d2 += d * d;
    loss_js += loss;
    loss_js_plus += whitened_loss(r.combined);
    loss_x += whitened_loss(x);
  }
  const double mean_d = sum_d / kDraws;
  const double se_d =
      std::sqrt((sum_d2 / kDraws - mean_d * mean_d) / (kDraws - 1));
  EXPECT_LT(std::abs(mean_d), 3.0 * se_d)
      << "mean d " << mean_d << ", se " << se_d;
  std::printf("MC: mean d %.4f se %.4f JS %.3f JS+ %.3f x %.3f\n", mean_d, se_d,
              loss_js / kDraws, loss_js_plus / kDraws, loss_x / kDraws);
  // Measured (seed 11): mean d 0.024, se 0.202; risks JS 11.66, JS⁺ 11.31,
  // x 49.85.
  EXPECT_LE(loss_js_plus, loss_js);
  EXPECT_LT(loss_js, loss_x);  // And both beat x (whitened risk p).
}

// The decisive case (docs/design.md §4): p = 5000 with per-draw variances
// log-uniform over 1e0..1e6, Q̂ estimated from K = 16 sub-batch draws as the
// learner does. With an exact target, whitened gives α⁺ ≈ 1 − 13/15 ≈ 0.13.
struct CalibrationData {
  static constexpr int kP = 5000, kK = 16;
  Eigen::VectorXd theta, x, q_hat, var_x;  // var_x: the true variance of x
  CalibrationData() : theta(kP), x(kP), q_hat(kP), var_x(kP) {
    Rng rng(5000);
    for (int i = 0; i < kP; ++i) {
      theta[i] = rng.Uniform(-1.0, 1.0);
      const double variance = std::pow(10.0, rng.Uniform(0.0, 6.0));
      const double sd = std::sqrt(variance);
      double draws[kK], mean = 0.0;
      for (double& d : draws) {
        d = theta[i] + sd * rng.Normal();
        mean += d / kK;
      }
      double ss = 0.0;
      for (double d : draws) ss += (d - mean) * (d - mean);
      x[i] = mean;
      q_hat[i] = ss / (kK - 1) / kK;
      var_x[i] = variance / kK;
    }
  }
  double WhitenedMse(const Eigen::VectorXd& estimate) const {
    return ((estimate - theta).array().square() / var_x.array()).sum();
  }
};

// Measured (seed 5000): whitened α⁺ = 0.1560 (ℓ/p = 1.1844, α0 = 0.1337),
// combined whitened error 123.9 vs x's 5091.8 (2.4 %). `bock` on the same
// data: p̃ = 211.1, c = 209.1, α⁺ = 0.9647 (α0 = 0.9638) — it barely shrinks,
// the failure docs/design.md §4 describes.
TEST(JamesSteinShrinkTest, WhitenedShrinksHardTowardsAnExactTarget) {
  const CalibrationData data;
  const ShrinkageResult r =
      JamesSteinShrink(data.x, data.theta, data.q_hat, ShrinkageOptions());
  const ShrinkageResult bock = JamesSteinShrink(
      data.x, data.theta, data.q_hat, WithConstant(JsConstant::kBock));
  std::printf(
      "whitened: alpha %.4f ell/p %.4f alpha0 %.4f mse %.1f (x: %.1f)\n"
      "bock: p_tilde %.1f c %.1f alpha %.4f alpha0 %.4f\n",
      r.alpha, r.ell / r.p, r.alpha0, data.WhitenedMse(r.combined),
      data.WhitenedMse(data.x), bock.p_tilde, bock.c, bock.alpha, bock.alpha0);
  EXPECT_LT(r.alpha, 0.5);
  EXPECT_LT(data.WhitenedMse(r.combined), 0.25 * data.WhitenedMse(data.x));
}

TEST(JamesSteinShrinkTest, EllOverPMatchesStudentFactorForExactTarget) {
  // Each whitened term is a squared t with K − 1 = 15 degrees of freedom:
  // E ℓ/p = 15/13 ≈ 1.154, standard error ≈ √(3.39/5000) ≈ 0.026.
  const CalibrationData data;
  const ShrinkageResult r =
      JamesSteinShrink(data.x, data.theta, data.q_hat, ShrinkageOptions());
  EXPECT_NEAR(r.ell / r.p, 15.0 / 13.0, 0.1);
  EXPECT_NEAR(r.alpha, r.alpha0, 0.05);
}

// Measured (seed 5000): α⁺ = 0.9144 (ℓ/p = 11.68; E ℓ/p = 10·15/13 ≈ 11.54).
TEST(JamesSteinShrinkTest, WhitenedKeepsXWhenTargetIsThreeSigmaOff) {
  const CalibrationData data;
  const Eigen::VectorXd target =
      data.theta + 3.0 * data.var_x.array().sqrt().matrix();
  const ShrinkageResult r =
      JamesSteinShrink(data.x, target, data.q_hat, ShrinkageOptions());
  std::printf("shifted target: alpha %.4f ell/p %.4f\n", r.alpha, r.ell / r.p);
  EXPECT_GT(r.alpha, 0.9);
}

}  // namespace
}  // namespace shrinkrl

namespace shrinkrl {
namespace {

TEST(BlockwiseShrinkTest, OneBlockEqualsPlainJamesStein) {
  Rng rng(21);
  const int p = 40;
  Eigen::VectorXd x(p), t(p), q(p);
  for (int i = 0; i < p; ++i) {
    q(i) = 0.5 + rng.Uniform();
    x(i) = rng.Normal();
    t(i) = x(i) + 0.3 * rng.Normal();
  }
  const ShrinkageResult plain = JamesSteinShrink(x, t, q, {});
  const BlockwiseShrinkageResult blocks =
      BlockwiseJamesSteinShrink(x, t, q, {{0, p}}, {});
  EXPECT_EQ(blocks.combined, plain.combined);
  EXPECT_DOUBLE_EQ(blocks.alpha, plain.alpha);
  EXPECT_DOUBLE_EQ(blocks.ell_over_p, plain.ell / p);
}

// Block 0's target is exact up to noise (alpha small); block 1's target is
// 10 standard deviations off (alpha 1): each block gets its own alpha.
TEST(BlockwiseShrinkTest, EachBlockGetsItsOwnAlpha) {
  Rng rng(22);
  const int p = 200;
  Eigen::VectorXd x(2 * p), t(2 * p), q = Eigen::VectorXd::Ones(2 * p);
  for (int i = 0; i < 2 * p; ++i) {
    const double mean = rng.Normal();
    x(i) = mean + rng.Normal();
    t(i) = i < p ? mean : mean + 10.0;
  }
  const BlockwiseShrinkageResult r =
      BlockwiseJamesSteinShrink(x, t, q, {{0, p}, {p, p}}, {});
  ASSERT_EQ(r.blocks.size(), 2u);
  EXPECT_LT(r.blocks[0].alpha, 0.2);
  EXPECT_GT(r.blocks[1].alpha, 0.98);
  EXPECT_NEAR(r.alpha, 0.5 * (r.blocks[0].alpha + r.blocks[1].alpha), 1e-12);
  EXPECT_EQ(r.combined.tail(p),
            FixedAlphaCombine(x.tail(p), t.tail(p), r.blocks[1].alpha));
}

TEST(BlockwiseShrinkTest, SmallBlocksJoinTheirNeighbour) {
  const std::vector<ShrinkageBlock> merged =
      MergeSmallBlocks({{0, 3}, {3, 100}, {103, 50}, {153, 6}}, 16);
  ASSERT_EQ(merged.size(), 2u);
  EXPECT_EQ(merged[0].offset, 0);
  EXPECT_EQ(merged[0].size, 103);  // The tiny first block joined the next.
  EXPECT_EQ(merged[1].offset, 103);
  EXPECT_EQ(merged[1].size, 56);  // The tiny last block joined the previous.
}

}  // namespace
}  // namespace shrinkrl
