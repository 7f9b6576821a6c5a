// The statistics of the gradient study (issue 14, the paper's Figures 1–2):
// the squared bias, variance and MSE of a gradient estimator against an
// estimated true gradient, from R independent estimates, in Euclidean or in
// whitened units, each with a jackknife standard error. Pure functions on
// caller-owned vectors: no state, safe from any thread; reductions in double.
#ifndef SHRINKRL_COMMON_GRADIENT_STUDY_H_
#define SHRINKRL_COMMON_GRADIENT_STUDY_H_

#include <Eigen/Core>
#include <vector>

namespace shrinkrl {

// The true gradient, estimated from a large independent sample.
struct StudyTruth {
  Eigen::VectorXd mean;  // The truth vector (e.g. the mean of T gradients).
  // Per-coordinate variance of `mean` itself (the truth batches' sample
  // variance / T), subtracted from the squared bias and the MSE so the
  // truth's own noise is not read as error; zero (or empty) for an exact
  // truth.
  Eigen::VectorXd variance_of_mean;
};

// Per-coordinate weights of a squared error: ‖e‖²_w = Σ w_i e_i².
// Euclidean units: w = 1. Whitened units: w_i = 1/q_i, q the diagonal
// variance of g_c, floored at relative_floor · mean(q) as JamesSteinShrink
// floors Q̂ (so a coordinate with zero variance does not weigh infinitely).
// REQUIRES (checked): every q_i finite and >= 0. All q zero: w = 1.
Eigen::VectorXd WhiteningWeights(const Eigen::VectorXd& q,
                                 double relative_floor = 1e-8);

// Squared bias, variance and MSE of one estimator, with standard errors.
struct ErrorStats {
  // ‖E g − truth‖²_w, estimated without bias: the U-statistic
  // Σ_{r≠s} (g_r − t)ᵀW(g_s − t) / (R(R − 1)) minus Σ_i w_i·var(truth)_i.
  // (The plug-in ‖ḡ − t‖² would add variance/R.) May be slightly negative.
  double sq_bias = 0.0;
  // E‖g − E g‖²_w: Σ_r ‖g_r − ḡ‖²_w / (R − 1) (the unbiased R − 1
  // convention).
  double variance = 0.0;
  // E‖g − truth‖²_w: mean_r ‖g_r − t‖²_w minus Σ_i w_i·var(truth)_i.
  // Equals sq_bias + variance exactly (up to rounding).
  double mse = 0.0;
  // Jackknife (leave-one-replicate-out) standard errors, conditional on the
  // truth: the truth's own sampling error is not in them.
  double sq_bias_se = 0.0;
  double variance_se = 0.0;
  double mse_se = 0.0;
};

// The error of `estimates` (R independent draws of one estimator)
// against `truth`, weighted by `weights` (WhiteningWeights, or ones).
// REQUIRES (checked): R >= 3; every estimate, truth.mean and weights of one
// size; truth.variance_of_mean empty or of that size.
ErrorStats EstimateError(const std::vector<Eigen::VectorXd>& estimates,
                         const StudyTruth& truth,
                         const Eigen::VectorXd& weights);

// Mean, min and max of the α⁺ values an estimator used (0s when empty).
struct AlphaSummary {
  double mean = 0.0;
  double min = 0.0;
  double max = 0.0;
};
AlphaSummary SummarizeAlphas(const std::vector<double>& alphas);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_GRADIENT_STUDY_H_
