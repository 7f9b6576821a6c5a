// The STS target (docs/design.md §4 "STS"): a recency-weighted average of past
// raw gradients, t = Σ_s w_s g_s / Σ_s w_s, the newest entry weighted most.
// Kept incrementally as a numerator vector and a weight sum, O(dim) per Add,
// so no history is stored. A GradientSmoother owns its state and is not
// thread-safe; the learner's update thread is its only user.
#ifndef SHRINKRL_COMMON_GRAD_SMOOTHER_H_
#define SHRINKRL_COMMON_GRAD_SMOOTHER_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

class GradientSmoother {
 public:
  // dim >= 0: the number of (policy) parameters every gradient has.
  explicit GradientSmoother(int dim);

  // Multiplies every existing entry's weight by `decay`, then adds g with
  // weight 1. `--sts-history batch` passes decay = ρ^M once per batch (g =
  // that batch's mean raw gradient), `inner` passes ρ per inner iteration, so
  // an entry of age a has weight ρ^a in the caller's units.
  // REQUIRES: g.size() == dim(), decay finite and in [0, 1] (0 forgets the
  // history). A non-finite g is not checked and stays in the target.
  void Add(const Eigen::VectorXd& g, double decay);

  // Forgets every entry (e.g. when the parameter layout changes).
  void Clear();

  bool empty() const { return count_ == 0; }
  // Entries added since construction or the last Clear (decayed ones too).
  int count() const { return static_cast<int>(count_); }
  int dim() const { return static_cast<int>(numerator_.size()); }

  // Σ w_s g_s / Σ w_s. REQUIRES: !empty() (no history → the caller uses
  // t = g_c and logs α⁺ empty).
  Eigen::VectorXd Target() const;

  // Weight of the newest entry (1) and of the oldest (the product of every
  // decay since it was added); 0 when empty.
  double newest_weight() const { return empty() ? 0.0 : 1.0; }
  double oldest_weight() const { return oldest_weight_; }
  double weight_sum() const { return weight_sum_; }

  // Exact state round trip for checkpoints (raw doubles, same-platform).
  std::string Serialize() const;
  // Rejects (and leaves this smoother unchanged) a state of the wrong size,
  // another dim, a bad tag or inconsistent weights.
  absl::Status Deserialize(const std::string& bytes);
  // The same state as a message (checkpoints); FromProto applies
  // Deserialize's checks.
  proto::SmootherState ToProto() const;
  absl::Status FromProto(const proto::SmootherState& state);

 private:
  Eigen::VectorXd numerator_;  // Σ w_s g_s
  double weight_sum_ = 0.0;    // Σ w_s
  double oldest_weight_ = 0.0;
  int64_t count_ = 0;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_GRAD_SMOOTHER_H_
