#include "common/shrinkage.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "common/check.h"

namespace shrinkrl {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// E[ℓ]/p for an exact, independent target when Q̂ comes from K sub-batches.
double ExpectedEllFactor(int num_subbatches) {
  if (num_subbatches <= 0) return 1.0;
  if (num_subbatches <= 3) return kInf;
  return static_cast<double>(num_subbatches - 1) / (num_subbatches - 3);
}

}  // namespace

absl::StatusOr<JsConstant> ParseJsConstant(std::string_view name) {
  if (name == "whitened") return JsConstant::kWhitened;
  if (name == "bock") return JsConstant::kBock;
  if (name == "euclid") return JsConstant::kEuclid;
  if (name == "calibrated") return JsConstant::kCalibrated;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown James–Stein constant '",
                   absl::string_view(name.data(), name.size()),
                   "'; expected one of: whitened, bock, euclid, calibrated"));
}

std::string_view JsConstantName(JsConstant constant) {
  switch (constant) {
    case JsConstant::kWhitened:
      return "whitened";
    case JsConstant::kBock:
      return "bock";
    case JsConstant::kEuclid:
      return "euclid";
    case JsConstant::kCalibrated:
      return "calibrated";
  }
  return "unknown";
}

double JamesSteinAlpha(double ell, double c, bool positive_part) {
  if (!positive_part) return 1.0 - c / ell;
  if (ell == 0.0) return 0.0;
  // std::clamp keeps a NaN ell visible as a NaN alpha.
  return std::clamp(1.0 - std::max(c, 0.0) / ell, 0.0, 1.0);
}

ShrinkageResult JamesSteinShrink(const Eigen::VectorXd& x,
                                 const Eigen::VectorXd& target,
                                 const Eigen::VectorXd& q_diag,
                                 const ShrinkageOptions& options) {
  SHRINKRL_CHECK(x.size() == target.size(), "x and target sizes differ");
  SHRINKRL_CHECK(x.size() == q_diag.size(), "x and q_diag sizes differ");
  SHRINKRL_CHECK(q_diag.allFinite(), "q_diag has a non-finite entry");
  SHRINKRL_CHECK(x.size() == 0 || q_diag.minCoeff() >= 0.0,
                 "q_diag has a negative entry");
  SHRINKRL_CHECK(std::isfinite(options.c_scale) && options.c_scale >= 0.0,
                 "c_scale must be finite and >= 0");
  SHRINKRL_CHECK(std::isfinite(options.relative_variance_floor) &&
                     options.relative_variance_floor >= 0.0,
                 "relative_variance_floor must be finite and >= 0");
  SHRINKRL_CHECK(options.constant != JsConstant::kCalibrated ||
                     (options.null_ell_over_p.has_value() &&
                      std::isfinite(*options.null_ell_over_p) &&
                      *options.null_ell_over_p >= 0.0),
                 "calibrated constant needs a finite null_ell_over_p >= 0");

  ShrinkageResult r;
  r.p = static_cast<int>(x.size());
  const Eigen::VectorXd diff = x - target;
  const double distance2 = diff.squaredNorm();
  r.distance = std::sqrt(distance2);

  double sum_q = 0.0, max_q = 0.0;
  r.ell = 0.0;
  if (r.p > 0) {
    const double floor = options.relative_variance_floor * q_diag.mean();
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      const double q = std::max(q_diag[i], floor);
      sum_q += q;
      max_q = std::max(max_q, q);
      const double d2 = diff[i] * diff[i];
      // A zero-variance coordinate (only possible when every q̂ is 0 or the
      // floor is 0) that disagrees with the target proves the target wrong.
      if (q > 0.0) {
        r.ell += d2 / q;
      } else if (d2 > 0.0) {
        r.ell = kInf;
      }
    }
  }
  // With every q 0 the shape of Q is undefined; p keeps "isotropic" meaning.
  r.p_tilde = max_q > 0.0 ? sum_q / max_q : static_cast<double>(r.p);

  switch (options.constant) {
    case JsConstant::kWhitened:
    case JsConstant::kBock:
    case JsConstant::kCalibrated: {
      const double dim =
          options.constant == JsConstant::kBock ? r.p_tilde : r.p;
      const double null_ratio = options.constant == JsConstant::kCalibrated
                                    ? *options.null_ell_over_p
                                    : 1.0;
      r.c = options.c_scale * null_ratio * (dim - 2.0);
      r.alpha = JamesSteinAlpha(r.ell, r.c);
      const double expected_ell =
          r.p == 0 ? 0.0 : r.p * ExpectedEllFactor(options.num_subbatches);
      r.alpha0 = JamesSteinAlpha(expected_ell, r.c);
      break;
    }
    case JsConstant::kEuclid:
      r.c = options.c_scale * (sum_q - 2.0 * max_q);
      r.alpha = JamesSteinAlpha(distance2, r.c);
      r.alpha0 = JamesSteinAlpha(sum_q, r.c);
      break;
  }
  r.clamped_low = r.alpha == 0.0;
  r.clamped_high = r.alpha == 1.0;

  r.combined = target + r.alpha * diff;
  const double change = (r.combined - x).norm();
  const double x_norm = x.norm();
  r.relative_change = x_norm > 0.0    ? change / x_norm
                      : change == 0.0 ? 0.0
                                      : kInf;
  return r;
}

SubBatchMoments::SubBatchMoments(Eigen::Index p)
    : sum_(Eigen::VectorXd::Zero(p)), sum_sq_(Eigen::VectorXd::Zero(p)) {}

void SubBatchMoments::Add(const Eigen::VectorXd& g) {
  SHRINKRL_CHECK(g.size() == sum_.size(), "sub-batch gradient size differs");
  sum_ += g;
  sum_sq_ += g.cwiseProduct(g);
  ++count_;
}

Eigen::VectorXd SubBatchMoments::Mean() const {
  SHRINKRL_CHECK(count_ >= 1, "no sub-batch gradient");
  return sum_ / count_;
}

Eigen::VectorXd SubBatchMoments::VarianceOfMean() const {
  SHRINKRL_CHECK(count_ >= 1, "no sub-batch gradient");
  if (count_ < 2) return Eigen::VectorXd::Zero(sum_.size());
  const Eigen::VectorXd mean = Mean();
  return ((sum_sq_ - count_ * mean.cwiseProduct(mean)) / (count_ - 1))
             .cwiseMax(0.0) /
         count_;
}

std::optional<double> CrossFittedNullEll(const SubBatchMoments& a,
                                         const SubBatchMoments& b,
                                         double relative_variance_floor) {
  SHRINKRL_CHECK(a.size() == b.size(), "cross-fitted null: sizes differ");
  if (a.count() < 2 || b.count() < 2) return std::nullopt;
  if (a.size() == 0) return 0.0;
  const Eigen::VectorXd diff = a.Mean() - b.Mean();
  const Eigen::VectorXd q = a.VarianceOfMean() + b.VarianceOfMean();
  const double floor = relative_variance_floor * q.mean();
  double ell = 0.0;
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    const double qi = std::max(q[i], floor);
    const double d2 = diff[i] * diff[i];
    if (qi > 0.0) {
      ell += d2 / qi;
    } else if (d2 > 0.0) {
      return kInf;
    }
  }
  return ell;
}

Eigen::VectorXd FixedAlphaCombine(const Eigen::VectorXd& x,
                                  const Eigen::VectorXd& target, double alpha) {
  SHRINKRL_CHECK(x.size() == target.size(), "x and target sizes differ");
  SHRINKRL_CHECK(std::isfinite(alpha), "alpha must be finite");
  return target + alpha * (x - target);
}

std::vector<ShrinkageBlock> MergeSmallBlocks(std::vector<ShrinkageBlock> blocks,
                                             int min_size) {
  std::vector<ShrinkageBlock> merged;
  for (const ShrinkageBlock& b : blocks) {
    if (!merged.empty() &&
        (b.size < min_size || merged.back().size < min_size)) {
      merged.back().size += b.size;
    } else {
      merged.push_back(b);
    }
  }
  return merged;
}

BlockwiseShrinkageResult BlockwiseJamesSteinShrink(
    const Eigen::VectorXd& x, const Eigen::VectorXd& target,
    const Eigen::VectorXd& q_diag, const std::vector<ShrinkageBlock>& blocks,
    const ShrinkageOptions& options) {
  SHRINKRL_CHECK(x.size() == target.size() && x.size() == q_diag.size(),
                 "blockwise shrinkage: size mismatch");
  BlockwiseShrinkageResult out;
  out.combined.resize(x.size());
  out.alpha = out.alpha0 = 0.0;
  double ell = 0.0;
  int covered = 0;
  for (const ShrinkageBlock& b : blocks) {
    SHRINKRL_CHECK(b.offset == covered && b.size > 0,
                   "blockwise shrinkage: blocks must tile the vector in order");
    ShrinkageResult r = JamesSteinShrink(
        x.segment(b.offset, b.size), target.segment(b.offset, b.size),
        q_diag.segment(b.offset, b.size), options);
    out.combined.segment(b.offset, b.size) = r.combined;
    r.combined.resize(0);
    const double w = static_cast<double>(b.size) / x.size();
    out.alpha += w * r.alpha;
    out.alpha0 += w * r.alpha0;
    ell += r.ell;
    out.c += r.c;
    out.p_tilde += r.p_tilde;
    out.clamped_low_fraction += r.clamped_low ? 1.0 : 0.0;
    out.clamped_high_fraction += r.clamped_high ? 1.0 : 0.0;
    out.blocks.push_back(std::move(r));
    covered += b.size;
  }
  SHRINKRL_CHECK(covered == x.size(), "blockwise shrinkage: blocks too short");
  out.ell_over_p = ell / std::max<Eigen::Index>(x.size(), 1);
  out.clamped_low_fraction /= std::max<size_t>(blocks.size(), 1);
  out.clamped_high_fraction /= std::max<size_t>(blocks.size(), 1);
  const double norm = x.norm();
  out.relative_change = norm > 0 ? (out.combined - x).norm() / norm : 0.0;
  out.distance = (x - target).norm();
  return out;
}

}  // namespace shrinkrl
