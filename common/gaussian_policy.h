// Diagonal Gaussian policy with a state-independent log-std: the mean is an
// MLP of the (normalized) observation. The flat parameter vector is
// [mean-network parameters | log_std], the layout every gradient and the
// wire use.
//
// Same threading rule as Mlp: const methods only write caller-owned outputs.
#ifndef SHRINKRL_COMMON_GAUSSIAN_POLICY_H_
#define SHRINKRL_COMMON_GAUSSIAN_POLICY_H_

#include <cmath>
#include <numbers>
#include <vector>

#include "common/mlp.h"
#include "common/random.h"

namespace shrinkrl {

template <typename Scalar>
class GaussianPolicy {
 public:
  using Matrix = RowMatrix<Scalar>;
  using Vec = Vector<Scalar>;

  // Mean = MLP obs -> hidden... -> act (tanh hidden layers); log_std = 0.
  GaussianPolicy(int obs_dim, int act_dim,
                 const std::vector<int>& hidden = {64, 64})
      : mean_net_(Sizes(obs_dim, hidden, act_dim), Activation::kTanh),
        log_std_(Vec::Zero(act_dim)) {}

  // docs/design.md §4: orthogonal, gain sqrt(2) hidden, 0.01 on the mean head.
  void Init(Rng& rng) {
    mean_net_.OrthogonalInit(rng, std::sqrt(2.0), 0.01);
    log_std_.setZero();
  }

  int obs_dim() const { return mean_net_.input_dim(); }
  int act_dim() const { return mean_net_.output_dim(); }
  int num_params() const { return mean_net_.num_params() + act_dim(); }
  // Offset of log_std in the flat vector.
  int log_std_offset() const { return mean_net_.num_params(); }

  Mlp<Scalar>& mean_net() { return mean_net_; }
  const Mlp<Scalar>& mean_net() const { return mean_net_; }
  Vec& log_std() { return log_std_; }
  const Vec& log_std() const { return log_std_; }

  Vec FlatParams() const {
    Vec flat(num_params());
    flat << mean_net_.params(), log_std_;
    return flat;
  }
  void SetFlatParams(const Eigen::Ref<const Vec>& flat) {
    SHRINKRL_CHECK(flat.size() == num_params(), "policy parameter size");
    mean_net_.params() = flat.head(mean_net_.num_params());
    log_std_ = flat.tail(act_dim());
  }

  // Means for a batch of observations (rows), kept in `ws` for Backward.
  void Mean(const Eigen::Ref<const Matrix>& obs,
            typename Mlp<Scalar>::Workspace* ws) const {
    mean_net_.Forward(obs, ws);
  }

  // actions = mean + std * N(0, 1), row by row, drawing from `rng`.
  void Sample(const Eigen::Ref<const Matrix>& mean, Rng& rng,
              Matrix* actions) const {
    actions->resize(mean.rows(), mean.cols());
    for (int i = 0; i < mean.rows(); ++i) {
      for (int j = 0; j < mean.cols(); ++j) {
        (*actions)(i, j) = mean(i, j) + std::exp(log_std_(j)) *
                                            static_cast<Scalar>(rng.Normal());
      }
    }
  }

  // log pi(a | s) per row.
  Vec LogProb(const Eigen::Ref<const Matrix>& mean,
              const Eigen::Ref<const Matrix>& actions) const {
    const Eigen::Array<Scalar, 1, Eigen::Dynamic> inv_std =
        (-log_std_.array()).exp().transpose();
    const Scalar constant =
        -log_std_.sum() - Scalar(0.5) * act_dim() *
                              std::log(Scalar(2) * std::numbers::pi_v<Scalar>);
    Vec out(mean.rows());
    for (int i = 0; i < mean.rows(); ++i) {
      const auto z = (actions.row(i) - mean.row(i)).array() * inv_std;
      out(i) = constant - Scalar(0.5) * z.square().sum();
    }
    return out;
  }

  // Gradient of L = sum_i w_i log pi(a_i | s_i) with respect to the means
  // (per row, into `grad_mean`) and log_std (ADDED to `grad_log_std`).
  void LogProbBackward(const Eigen::Ref<const Matrix>& mean,
                       const Eigen::Ref<const Matrix>& actions,
                       const Eigen::Ref<const Vec>& weights, Matrix* grad_mean,
                       Eigen::Ref<Vec> grad_log_std) const {
    const Eigen::Array<Scalar, 1, Eigen::Dynamic> inv_std =
        (-log_std_.array()).exp().transpose();
    grad_mean->resize(mean.rows(), mean.cols());
    for (int i = 0; i < mean.rows(); ++i) {
      const Eigen::Array<Scalar, 1, Eigen::Dynamic> z =
          (actions.row(i) - mean.row(i)).array() * inv_std;
      // d log pi / d mean = z / std;  d log pi / d log_std = z^2 - 1.
      grad_mean->row(i) = weights(i) * (z * inv_std).matrix();
      grad_log_std +=
          (weights(i) * (z.square() - Scalar(1))).matrix().transpose();
    }
  }

  // Entropy of the (state-independent) action distribution.
  Scalar Entropy() const {
    return log_std_.sum() +
           Scalar(0.5) * act_dim() *
               (Scalar(1) + std::log(Scalar(2) * std::numbers::pi_v<Scalar>));
  }

  // KL(old || this) per row, for old means/log-std of the behaviour policy.
  Vec KlFrom(const Eigen::Ref<const Matrix>& old_mean,
             const Eigen::Ref<const Vec>& old_log_std,
             const Eigen::Ref<const Matrix>& mean) const {
    const Eigen::Array<Scalar, 1, Eigen::Dynamic> old_var =
        (Scalar(2) * old_log_std.array()).exp().transpose();
    const Eigen::Array<Scalar, 1, Eigen::Dynamic> inv_var =
        (Scalar(-2) * log_std_.array()).exp().transpose();
    const Scalar log_ratio = (log_std_ - old_log_std).sum();
    Vec out(mean.rows());
    for (int i = 0; i < mean.rows(); ++i) {
      const auto diff2 = (old_mean.row(i) - mean.row(i)).array().square();
      out(i) = log_ratio + Scalar(0.5) * ((old_var + diff2) * inv_var).sum() -
               Scalar(0.5) * act_dim();
    }
    return out;
  }

 private:
  static std::vector<int> Sizes(int in, const std::vector<int>& hidden,
                                int out) {
    std::vector<int> sizes{in};
    sizes.insert(sizes.end(), hidden.begin(), hidden.end());
    sizes.push_back(out);
    return sizes;
  }

  Mlp<Scalar> mean_net_;
  Vec log_std_;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_GAUSSIAN_POLICY_H_
