// Positive-part James–Stein shrinkage of an unbiased gradient x towards a
// target t with diagonal covariance Q (docs/design.md §4 "James–Stein"), and
// the fixed-α combination of the paper's fixed-weight baselines. Pure functions
// on caller-owned vectors: no state, safe from any thread. All statistics are
// in double; inputs are never modified.
#ifndef SHRINKRL_COMMON_SHRINKAGE_H_
#define SHRINKRL_COMMON_SHRINKAGE_H_

#include <Eigen/Core>
#include <optional>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace shrinkrl {

// How the shrinkage constant c is chosen (`--js-c`).
enum class JsConstant {
  // c = c_scale·(p − 2): the James–Stein constant where Q is the identity.
  kWhitened,
  // c = c_scale·(p̃ − 2), p̃ = Σq/max q: the paper's eq. (6)–(7) literally.
  kBock,
  // α⁺ = clip(1 − c_scale·(Σq − 2 max q)/‖x − t‖², 0, 1): Euclidean units.
  kEuclid,
  // c = c_scale·(ℓ̂_null/p)·(p − 2): the whitened constant scaled by the
  // measured cross-fitted null ratio (CrossFittedNullEll), i.e. by what two
  // independent unbiased estimates of this batch look like to each other in
  // the units of Q̂. Needs ShrinkageOptions::null_ell_over_p.
  kCalibrated,
};

// "whitened" | "bock" | "euclid" | "calibrated". The error names the value
// and the choices.
absl::StatusOr<JsConstant> ParseJsConstant(std::string_view name);
// Inverse of ParseJsConstant, for logs and run configs.
std::string_view JsConstantName(JsConstant constant);

struct ShrinkageOptions {
  JsConstant constant = JsConstant::kWhitened;
  // Multiplies c; must be finite and >= 0.
  double c_scale = 1.0;
  // q_i is floored at relative_variance_floor · mean(q̂), so a coordinate with
  // (numerically) zero estimated variance cannot make ℓ infinite. >= 0.
  double relative_variance_floor = 1e-8;
  // K, the number of gradient sub-batches behind Q̂. Only used for alpha0:
  // with Q̂ estimated from K draws, E[ℓ] = p·(K−1)/(K−3) for an exact
  // independent target (each whitened term is a squared Student t with K−1
  // degrees of freedom). K <= 0 means Q is known exactly (factor 1);
  // K in 1..3 has E[ℓ] = ∞, so alpha0 = 1.
  int num_subbatches = 16;
  // ℓ̂_null/p of the gradient being shrunk (CrossFittedNullEll / p). Only
  // used, and then required (checked: set, finite, >= 0), by kCalibrated.
  std::optional<double> null_ell_over_p;
};

struct ShrinkageResult {
  Eigen::VectorXd combined;  // t + alpha·(x − t)
  double alpha = 1.0;        // α⁺ in [0, 1]
  double ell = 0.0;          // Σ (x_i − t_i)²/q_i with the floored q
  int p = 0;                 // number of coordinates
  double p_tilde = 0.0;      // Σq / max q (floored q; p when every q is 0)
  // The constant actually used. whitened/bock/calibrated: in whitened units
  // (compared with ℓ); euclid: c_scale·(Σq − 2 max q), in Euclidean units
  // (compared with ‖x − t‖²).
  double c = 0.0;
  // α⁺ an exact independent target would get. whitened/bock/calibrated: ℓ
  // replaced by its expectation p·(K−1)/(K−3) (see num_subbatches).
  // euclid: ‖x − t‖² replaced by its expectation Σq (no K factor:
  // E Σq̂ = Σq).
  double alpha0 = 1.0;
  bool clamped_low = false;      // α⁺ == 0
  bool clamped_high = false;     // α⁺ == 1
  double relative_change = 0.0;  // ‖combined − x‖/‖x‖ (0 if both are 0)
  double distance = 0.0;         // ‖x − t‖
};

// The James–Stein coefficient for a statistic ell (ℓ, or ‖x − t‖² for euclid)
// and constant c. positive_part: α⁺ = clip(1 − max(c, 0)/ell, 0, 1), and 0
// when ell == 0 (x equals the target, so α does not matter; 0 keeps "the
// target is perfect" readable in the logs). Without positive_part: the plain
// James–Stein 1 − c/ell, unclipped (for risk studies; −∞ at ell == 0 for
// c > 0). ell = +∞ (a coordinate with zero variance that disagrees) gives 1.
double JamesSteinAlpha(double ell, double c, bool positive_part = true);

// Shrinks x towards target with diagonal covariance q_diag (docs/design.md §4).
// REQUIRES (checked, programmer errors): equal sizes; every q_i finite and
// >= 0; valid options. Non-finite x or target are not checked: they give a
// non-finite alpha, which the caller's divergence checks then see.
ShrinkageResult JamesSteinShrink(const Eigen::VectorXd& x,
                                 const Eigen::VectorXd& target,
                                 const Eigen::VectorXd& q_diag,
                                 const ShrinkageOptions& options);

// A contiguous range of coordinates shrunk with its own α (one parameter
// tensor: a layer's weights, its bias, the log-std).
struct ShrinkageBlock {
  int offset = 0;
  int size = 0;
};

// Blocks smaller than `min_size` are merged into the block before them (the
// first into the one after), so no block is too small for James–Stein to
// act on (a block of p ≤ 2 would always keep x).
std::vector<ShrinkageBlock> MergeSmallBlocks(std::vector<ShrinkageBlock> blocks,
                                             int min_size);

struct BlockwiseShrinkageResult {
  Eigen::VectorXd combined;
  std::vector<ShrinkageResult> blocks;  // Per block (combined left empty).
  // Aggregates for the per-iteration log: α and α0 weighted by block size,
  // ℓ/p = Σℓ / Σp, the fraction of blocks clamped at 0 / 1, and the
  // relative change and distance of the whole vectors.
  double alpha = 1.0;
  double alpha0 = 1.0;
  double ell_over_p = 0.0;
  double c = 0.0;        // Σ c over blocks.
  double p_tilde = 0.0;  // Σ p̃ over blocks.
  double clamped_low_fraction = 0.0;
  double clamped_high_fraction = 0.0;
  double relative_change = 0.0;
  double distance = 0.0;
};

// JamesSteinShrink on each block separately (`--js-blockwise`); with
// kCalibrated every block's c uses the whole vector's null_ell_over_p,
// c_b = c_scale·(ℓ̂_null/p)·(p_b − 2). REQUIRES: the blocks tile
// [0, x.size()) in order.
BlockwiseShrinkageResult BlockwiseJamesSteinShrink(
    const Eigen::VectorXd& x, const Eigen::VectorXd& target,
    const Eigen::VectorXd& q_diag, const std::vector<ShrinkageBlock>& blocks,
    const ShrinkageOptions& options);

// The mean of sub-batch gradients and the diagonal covariance estimate of
// that mean, accumulated one sub-batch at a time: Q̂ as the learner computes
// it (docs/design.md §4 "Gradient sub-batches and Q̂") — the sample variance
// of the count gradients (count − 1 denominator, clamped at 0) / count.
class SubBatchMoments {
 public:
  explicit SubBatchMoments(Eigen::Index p);
  void Add(const Eigen::VectorXd& g);
  int count() const { return count_; }
  Eigen::Index size() const { return sum_.size(); }
  // REQUIRES: count() >= 1.
  Eigen::VectorXd Mean() const;
  // Zero when count() == 1. REQUIRES: count() >= 1.
  Eigen::VectorXd VarianceOfMean() const;

 private:
  Eigen::VectorXd sum_, sum_sq_;
  int count_ = 0;
};

// The cross-fitted null (issue 14): the batch's K sub-batches cut into two
// contiguous halves A and B, each with its own mean g and Q̂ q,
//   ℓ̂_null = Σ_i (g_A,i − g_B,i)² / (q_A,i + q_B,i),
// what two independent unbiased estimates look like to each other in the
// units of Q̂ — the ℓ an exact target should be compared with, measured on
// the batch itself. E[ℓ̂_null]/p = (K − 2)/(K − 4) for Gaussian noise (each
// term is a squared Student t with K − 2 degrees of freedom); it rises
// where Q̂ underestimates the variance (e.g. correlated neighbouring
// sub-batches). (The contrast (g_A − g_B)/2 whitened by the full batch's Q̂
// is not a null: it averages exactly p whatever the noise.) The sum
// q_A + q_B is floored at relative_variance_floor · its mean, as
// JamesSteinShrink floors q. nullopt unless both halves have count >= 2;
// +∞ when a coordinate with zero floored variance differs. REQUIRES
// (checked): equal sizes.
std::optional<double> CrossFittedNullEll(const SubBatchMoments& a,
                                         const SubBatchMoments& b,
                                         double relative_variance_floor = 1e-8);

// target + alpha·(x − target). REQUIRES: equal sizes, finite alpha.
Eigen::VectorXd FixedAlphaCombine(const Eigen::VectorXd& x,
                                  const Eigen::VectorXd& target, double alpha);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_SHRINKAGE_H_
