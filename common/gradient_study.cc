#include "common/gradient_study.h"

#include <algorithm>
#include <cmath>

#include "common/check.h"

namespace shrinkrl {
namespace {

// The three statistics from the sums over n replicates of e_r = g_r − t:
// s1 = Σ e_r and s2 = Σ ‖e_r‖²_w, with s1w = ‖s1‖²_w.
//   Σ_{r≠s} e_rᵀW e_s = s1w − s2,  Σ ‖e_r − ē‖²_w = s2 − s1w/n.
struct Sums {
  double s1w = 0.0;
  double s2 = 0.0;
  double n = 0.0;
};

ErrorStats FromSums(const Sums& s, double truth_noise) {
  ErrorStats out;
  out.sq_bias = (s.s1w - s.s2) / (s.n * (s.n - 1)) - truth_noise;
  out.variance = (s.s2 - s.s1w / s.n) / (s.n - 1);
  out.mse = s.s2 / s.n - truth_noise;
  return out;
}

}  // namespace

Eigen::VectorXd WhiteningWeights(const Eigen::VectorXd& q,
                                 double relative_floor) {
  SHRINKRL_CHECK(q.allFinite() && (q.array() >= 0).all(),
                 "variances must be finite and >= 0");
  SHRINKRL_CHECK(relative_floor >= 0, "relative_floor must be >= 0");
  const double mean = q.size() > 0 ? q.mean() : 0.0;
  if (mean <= 0) return Eigen::VectorXd::Ones(q.size());
  return q.array().max(relative_floor * mean).inverse().matrix();
}

ErrorStats EstimateError(const std::vector<Eigen::VectorXd>& estimates,
                         const StudyTruth& truth,
                         const Eigen::VectorXd& weights) {
  const int r = static_cast<int>(estimates.size());
  SHRINKRL_CHECK(r >= 3, "the gradient study needs R >= 3 estimates");
  const Eigen::Index p = truth.mean.size();
  SHRINKRL_CHECK(weights.size() == p, "weights and truth sizes differ");
  SHRINKRL_CHECK(
      truth.variance_of_mean.size() == 0 || truth.variance_of_mean.size() == p,
      "truth variance and truth sizes differ");
  const double truth_noise = truth.variance_of_mean.size() == 0
                                 ? 0.0
                                 : weights.dot(truth.variance_of_mean);
  std::vector<Eigen::VectorXd> errors;
  errors.reserve(r);
  Eigen::VectorXd s1 = Eigen::VectorXd::Zero(p);
  for (const Eigen::VectorXd& g : estimates) {
    SHRINKRL_CHECK(g.size() == p, "estimate and truth sizes differ");
    errors.push_back(g - truth.mean);
    s1 += errors.back();
  }
  const Eigen::VectorXd ws1 = weights.cwiseProduct(s1);
  std::vector<double> sq(r), cross(r);  // ‖e_i‖²_w and s1ᵀW e_i.
  Sums all{.s1w = s1.dot(ws1), .n = static_cast<double>(r)};
  for (int i = 0; i < r; ++i) {
    sq[i] = errors[i].dot(weights.cwiseProduct(errors[i]));
    cross[i] = ws1.dot(errors[i]);
    all.s2 += sq[i];
  }
  ErrorStats out = FromSums(all, truth_noise);
  // Jackknife: θ̂_(i) without replicate i; se² = (R−1)/R Σ (θ̂_(i) − θ̄)².
  std::vector<ErrorStats> loo(r);
  ErrorStats loo_mean;
  for (int i = 0; i < r; ++i) {
    const Sums s{.s1w = all.s1w - 2 * cross[i] + sq[i],
                 .s2 = all.s2 - sq[i],
                 .n = all.n - 1};
    loo[i] = FromSums(s, truth_noise);
    loo_mean.sq_bias += loo[i].sq_bias / r;
    loo_mean.variance += loo[i].variance / r;
    loo_mean.mse += loo[i].mse / r;
  }
  for (const ErrorStats& l : loo) {
    out.sq_bias_se += std::pow(l.sq_bias - loo_mean.sq_bias, 2);
    out.variance_se += std::pow(l.variance - loo_mean.variance, 2);
    out.mse_se += std::pow(l.mse - loo_mean.mse, 2);
  }
  const double factor = (r - 1.0) / r;
  out.sq_bias_se = std::sqrt(factor * out.sq_bias_se);
  out.variance_se = std::sqrt(factor * out.variance_se);
  out.mse_se = std::sqrt(factor * out.mse_se);
  return out;
}

AlphaSummary SummarizeAlphas(const std::vector<double>& alphas) {
  if (alphas.empty()) return {};
  AlphaSummary out{.min = alphas.front(), .max = alphas.front()};
  for (double a : alphas) {
    out.mean += a / static_cast<double>(alphas.size());
    out.min = std::min(out.min, a);
    out.max = std::max(out.max, a);
  }
  return out;
}

}  // namespace shrinkrl
