#include "common/gradient_study.h"

#include <cmath>
#include <vector>

#include "common/random.h"
#include "common/shrinkage.h"
#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

// A synthetic estimation problem with a known answer: p coordinates, the
// true gradient mu, an unbiased estimator g = mu + sigma∘z and a target
// t = mu + b + tau∘z' (z, z' independent standard normals). For
// g_α = t + α(g − t) (FixedAlphaCombine), in the units ‖e‖²_w = Σ w_i e_i²:
//   squared bias = (1 − α)² ‖b‖²_w,
//   variance     = α² Σ w σ² + (1 − α)² Σ w τ².
struct Synthetic {
  static constexpr int kP = 40;
  Eigen::VectorXd mu = Eigen::VectorXd::LinSpaced(kP, -1.0, 2.0);
  Eigen::VectorXd sigma = Eigen::VectorXd::LinSpaced(kP, 0.2, 1.5);
  Eigen::VectorXd tau = Eigen::VectorXd::LinSpaced(kP, 0.5, 0.1);
  Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(kP, 0.3, -0.2);

  Eigen::VectorXd Draw(Rng& rng, const Eigen::VectorXd& scale) const {
    Eigen::VectorXd z(kP);
    for (int i = 0; i < kP; ++i) z[i] = rng.Normal();
    return scale.cwiseProduct(z);
  }
  Eigen::VectorXd Estimate(Rng& rng) const { return mu + Draw(rng, sigma); }
  Eigen::VectorXd Target(Rng& rng) const { return mu + b + Draw(rng, tau); }

  double SqBias(double alpha, const Eigen::VectorXd& w) const {
    return std::pow(1 - alpha, 2) * w.dot(b.cwiseAbs2());
  }
  double Variance(double alpha, const Eigen::VectorXd& w) const {
    return alpha * alpha * w.dot(sigma.cwiseAbs2()) +
           std::pow(1 - alpha, 2) * w.dot(tau.cwiseAbs2());
  }
};

// A truth known exactly (no variance of its own to subtract).
StudyTruth ExactTruth(const Eigen::VectorXd& mean) {
  StudyTruth truth;
  truth.mean = mean;
  return truth;
}

// R draws of t + α(g − t), one fresh (g, t) pair each.
std::vector<Eigen::VectorXd> FixedAlphaDraws(const Synthetic& s, double alpha,
                                             int r, Rng& rng) {
  std::vector<Eigen::VectorXd> out;
  for (int i = 0; i < r; ++i) {
    const Eigen::VectorXd g = s.Estimate(rng);
    out.push_back(FixedAlphaCombine(g, s.Target(rng), alpha));
  }
  return out;
}

void ExpectMatchesClosedForm(const ErrorStats& e, double sq_bias,
                             double variance) {
  EXPECT_NEAR(e.sq_bias, sq_bias, 3 * e.sq_bias_se);
  EXPECT_NEAR(e.variance, variance, 3 * e.variance_se);
  EXPECT_NEAR(e.mse, sq_bias + variance, 3 * e.mse_se);
  EXPECT_GT(e.sq_bias_se, 0);
  EXPECT_GT(e.variance_se, 0);
}

TEST(EstimateErrorTest, UnbiasedEstimatorMatchesClosedFormInEuclideanUnits) {
  const Synthetic s;
  Rng rng(1);
  std::vector<Eigen::VectorXd> draws;
  for (int i = 0; i < 200; ++i) draws.push_back(s.Estimate(rng));
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(Synthetic::kP);
  ExpectMatchesClosedForm(EstimateError(draws, ExactTruth(s.mu), ones), 0.0,
                          s.sigma.squaredNorm());
}

TEST(EstimateErrorTest, WhitenedVarianceOfTheUnbiasedEstimatorIsP) {
  const Synthetic s;
  Rng rng(2);
  std::vector<Eigen::VectorXd> draws;
  for (int i = 0; i < 200; ++i) draws.push_back(s.Estimate(rng));
  const Eigen::VectorXd w = WhiteningWeights(s.sigma.cwiseAbs2());
  const ErrorStats e = EstimateError(draws, ExactTruth(s.mu), w);
  ExpectMatchesClosedForm(e, 0.0, Synthetic::kP);
}

TEST(EstimateErrorTest, FixedAlphaMatchesClosedFormsInBothUnits) {
  const Synthetic s;
  Rng rng(3);
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(Synthetic::kP);
  const Eigen::VectorXd w = WhiteningWeights(s.sigma.cwiseAbs2());
  for (double alpha : {0.25, 0.5, 0.75}) {
    SCOPED_TRACE(alpha);
    const std::vector<Eigen::VectorXd> draws =
        FixedAlphaDraws(s, alpha, 300, rng);
    for (const Eigen::VectorXd& weights : {ones, w}) {
      ExpectMatchesClosedForm(EstimateError(draws, ExactTruth(s.mu), weights),
                              s.SqBias(alpha, weights),
                              s.Variance(alpha, weights));
    }
  }
}

TEST(EstimateErrorTest, TargetAloneHasItsBiasAndVariance) {
  const Synthetic s;
  Rng rng(4);
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(Synthetic::kP);
  ExpectMatchesClosedForm(
      EstimateError(FixedAlphaDraws(s, 0.0, 300, rng), ExactTruth(s.mu), ones),
      s.b.squaredNorm(), s.tau.squaredNorm());
}

TEST(EstimateErrorTest, MseIsSquaredBiasPlusVariance) {
  const Synthetic s;
  Rng rng(5);
  const ErrorStats e =
      EstimateError(FixedAlphaDraws(s, 0.5, 20, rng), ExactTruth(s.mu),
                    WhiteningWeights(s.sigma.cwiseAbs2()));
  EXPECT_NEAR(e.mse, e.sq_bias + e.variance, 1e-12 * e.mse);
}

// A truth that is itself a mean of T noisy draws: with its variance
// subtracted, an unbiased estimator's squared bias is again 0; without it,
// the truth's noise Σσ²/T would read as bias.
TEST(EstimateErrorTest, SubtractingTheTruthsVarianceRemovesItsNoise) {
  const Synthetic s;
  Rng rng(6);
  constexpr int kTruthDraws = 40;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(Synthetic::kP);
  Eigen::VectorXd sum_sq = Eigen::VectorXd::Zero(Synthetic::kP);
  for (int i = 0; i < kTruthDraws; ++i) {
    const Eigen::VectorXd g = s.Estimate(rng);
    sum += g;
    sum_sq += g.cwiseAbs2();
  }
  const Eigen::VectorXd mean = sum / kTruthDraws;
  const Eigen::VectorXd sample_var =
      (sum_sq - kTruthDraws * mean.cwiseAbs2()) / (kTruthDraws - 1);
  const StudyTruth truth{.mean = mean,
                         .variance_of_mean = sample_var / kTruthDraws};
  std::vector<Eigen::VectorXd> draws;
  for (int i = 0; i < 400; ++i) draws.push_back(s.Estimate(rng));
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(Synthetic::kP);
  const ErrorStats with = EstimateError(draws, truth, ones);
  const ErrorStats without = EstimateError(draws, ExactTruth(mean), ones);
  const double truth_noise = s.sigma.squaredNorm() / kTruthDraws;
  // The truth's own error (‖η‖² − its estimate) is outside the SE; it is
  // about sqrt(2 Σσ⁴)/T ≈ 0.04 here, so allow it on top of 3 SE.
  const double slack =
      std::sqrt(2 * s.sigma.array().pow(4).sum()) / kTruthDraws;
  EXPECT_NEAR(with.sq_bias, 0.0, 3 * (with.sq_bias_se + slack));
  EXPECT_NEAR(without.sq_bias, truth_noise, 3 * (without.sq_bias_se + slack));
  EXPECT_GT(without.sq_bias - with.sq_bias, 0.5 * truth_noise);
}

// Over many independent studies of R = 20, (estimate − truth)/se has a
// standard deviation near 1: the jackknife SEs are the right size.
TEST(EstimateErrorTest, StandardErrorsAreCalibrated) {
  const Synthetic s;
  Rng rng(7);
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(Synthetic::kP);
  constexpr int kStudies = 400;
  double z2_bias = 0.0, z2_var = 0.0;
  for (int k = 0; k < kStudies; ++k) {
    const ErrorStats e =
        EstimateError(FixedAlphaDraws(s, 0.5, 20, rng), ExactTruth(s.mu), ones);
    z2_bias += std::pow((e.sq_bias - s.SqBias(0.5, ones)) / e.sq_bias_se, 2);
    z2_var += std::pow((e.variance - s.Variance(0.5, ones)) / e.variance_se, 2);
  }
  EXPECT_NEAR(std::sqrt(z2_bias / kStudies), 1.0, 0.25);
  EXPECT_NEAR(std::sqrt(z2_var / kStudies), 1.0, 0.25);
}

TEST(WhiteningWeightsTest, FloorsAZeroVarianceAtTheRelativeFloor) {
  const Eigen::VectorXd w = WhiteningWeights(Eigen::Vector3d(1.0, 2.0, 0.0));
  EXPECT_DOUBLE_EQ(w[0], 1.0);
  EXPECT_DOUBLE_EQ(w[1], 0.5);
  EXPECT_DOUBLE_EQ(w[2], 1.0 / (1e-8 * 1.0));
}

TEST(WhiteningWeightsTest, AllZeroVariancesGiveEuclideanUnits) {
  EXPECT_EQ(WhiteningWeights(Eigen::Vector2d::Zero()), Eigen::Vector2d::Ones());
}

TEST(SummarizeAlphasTest, GivesMeanMinAndMax) {
  const AlphaSummary a = SummarizeAlphas({0.2, 1.0, 0.6});
  EXPECT_NEAR(a.mean, 0.6, 1e-12);
  EXPECT_EQ(a.min, 0.2);
  EXPECT_EQ(a.max, 1.0);
}

}  // namespace
}  // namespace shrinkrl
