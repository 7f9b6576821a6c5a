// Adam with bias correction and optional global-norm gradient clipping.
// Moments are kept in the template's scalar: double for the learner (`Adam`),
// float for the dynamics model (`BasicAdam<float>`, as PyTorch keeps them),
// where the moments of its 274 k parameters are memory traffic in every
// training step. Parameters may be float or double; checkpoints hold the
// moments as doubles either way. Owns only its moment estimates; not
// thread-safe.
#ifndef SHRINKRL_COMMON_ADAM_H_
#define SHRINKRL_COMMON_ADAM_H_

#include <Eigen/Dense>
#include <string>

#include "absl/status/status.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

struct AdamOptions {
  double learning_rate = 3e-4;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double epsilon = 1e-8;
  // If > 0, the gradient is scaled down to this global L2 norm first.
  double max_grad_norm = 0.0;
};

template <typename Moment>
class BasicAdam {
 public:
  using MomentVector = Eigen::Matrix<Moment, Eigen::Dynamic, 1>;

  BasicAdam(int dim, AdamOptions options);

  int dim() const { return static_cast<int>(m_.size()); }
  int64_t steps() const { return t_; }
  const AdamOptions& options() const { return options_; }
  // For learning-rate annealing.
  void set_learning_rate(double lr) { options_.learning_rate = lr; }

  // params -= lr * m_hat / (sqrt(v_hat) + eps) for gradient `grad` of the
  // loss being minimized.
  template <typename Scalar>
  void Step(Eigen::Ref<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> params,
            const Eigen::VectorXd& grad);
  // The same for a single-precision gradient (no double copy of it).
  void Step(Eigen::Ref<Eigen::VectorXf> params,
            const Eigen::Ref<const Eigen::VectorXf>& grad);

  proto::AdamState ToProto(const std::string& name) const;
  absl::Status FromProto(const proto::AdamState& state);
  // The same options, step count and moments, bit for bit.
  bool SameState(const BasicAdam& other) const;

 private:
  template <typename Param, typename Grad>
  void StepImpl(Param* params, const Grad* grad, int n);

  AdamOptions options_;
  int64_t t_ = 0;
  MomentVector m_;
  MomentVector v_;
};

using Adam = BasicAdam<double>;

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_ADAM_H_
