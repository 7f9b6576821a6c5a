// Running mean/variance normalizer with clipping. Statistics are kept in
// double as (count, mean, M2) so that statistics gathered separately (by
// several actors, or batch by batch) merge exactly into those of the
// concatenated data (Chan et al.'s parallel update).
//
// Not thread-safe; the learner is its only writer.
#ifndef SHRINKRL_COMMON_NORMALIZER_H_
#define SHRINKRL_COMMON_NORMALIZER_H_

#include <Eigen/Dense>
#include <span>

#include "absl/status/status.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

class RunningNormalizer {
 public:
  // `clip` bounds normalized values to [-clip, clip]; `epsilon` is added to
  // the variance before the square root.
  explicit RunningNormalizer(int dim, double clip = 10.0,
                             double epsilon = 1e-8);

  int dim() const { return static_cast<int>(mean_.size()); }
  double count() const { return count_; }
  const Eigen::VectorXd& mean() const { return mean_; }
  // Population variance (M2 / count); 1 before any data.
  Eigen::VectorXd variance() const;

  // Adds the rows of `batch` (n x dim, row-major) to the statistics.
  void Update(std::span<const double> batch);
  // Adds another normalizer's statistics, as if its data had been Updated.
  void Merge(const RunningNormalizer& other);

  // clip((x - mean) / sqrt(var + eps)) in place, for every dim-sized row;
  // the identity before any data (so a fresh or disabled normalizer never
  // clips raw values).
  template <typename Scalar>
  void Normalize(std::span<Scalar> rows) const;

  proto::NormalizerState ToProto() const;
  // Errors (dimension mismatch, negative count) name what is wrong.
  absl::Status FromProto(const proto::NormalizerState& state);

 private:
  void AddMoments(double count, const Eigen::VectorXd& mean,
                  const Eigen::VectorXd& m2);

  double clip_;
  double epsilon_;
  double count_ = 0.0;
  Eigen::VectorXd mean_;
  Eigen::VectorXd m2_;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_NORMALIZER_H_
