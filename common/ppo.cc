#include "common/ppo.h"

#include <algorithm>
#include <cmath>

#include "common/check.h"

namespace shrinkrl {
namespace {

// Per-sample quantities of the clipped surrogate shared by loss and gradient.
struct SurrogateTerms {
  Eigen::VectorXd ratio;
  Eigen::VectorXd loss;         // Per-sample loss contribution (not averaged).
  Eigen::VectorXd dloss_dlogp;  // d(per-sample loss)/d log pi.
};

template <typename Scalar>
SurrogateTerms Surrogate(const GaussianPolicy<Scalar>& policy,
                         const PpoBatch<Scalar>& batch,
                         const PpoOptions& options,
                         typename Mlp<Scalar>::Workspace* ws) {
  policy.Mean(batch.obs, ws);
  const Vector<Scalar> logp = policy.LogProb(ws->output(), batch.actions);
  const int n = batch.size();
  const double eps = options.clip_epsilon;
  SurrogateTerms t;
  t.ratio.resize(n);
  t.loss.resize(n);
  t.dloss_dlogp.resize(n);
  for (int i = 0; i < n; ++i) {
    const double r = std::exp(static_cast<double>(logp(i)) -
                              static_cast<double>(batch.old_log_prob(i)));
    const double a = batch.advantages(i);
    const double unclipped = r * a;
    const double clipped = std::clamp(r, 1.0 - eps, 1.0 + eps) * a;
    t.ratio(i) = r;
    // min() picks the unclipped term exactly when it does not exceed the
    // clipped one; only then does the sample carry gradient.
    if (unclipped <= clipped) {
      t.loss(i) = -unclipped;
      t.dloss_dlogp(i) = -unclipped;  // d(-r a)/d log pi = -r a.
    } else {
      t.loss(i) = -clipped;
      t.dloss_dlogp(i) = 0.0;
    }
  }
  return t;
}

}  // namespace

std::vector<int> SubBatchBounds(int n, int k) {
  k = std::max(1, std::min(k, n));
  std::vector<int> bounds(k + 1);
  for (int j = 0; j <= k; ++j) {
    bounds[j] = static_cast<int>(static_cast<long long>(n) * j / k);
  }
  return bounds;
}

template <typename Scalar>
double PpoPolicyLoss(const GaussianPolicy<Scalar>& policy,
                     const PpoBatch<Scalar>& batch, const PpoOptions& options) {
  typename Mlp<Scalar>::Workspace ws;
  return Surrogate(policy, batch, options, &ws).loss.mean();
}

template <typename Scalar>
PolicyGradientStats PpoPolicyGradient(const GaussianPolicy<Scalar>& policy,
                                      const PpoBatch<Scalar>& batch,
                                      const PpoOptions& options,
                                      int num_subbatches,
                                      PpoWorkspace<Scalar>* workspace) {
  SHRINKRL_CHECK(batch.size() > 0, "empty PPO batch");
  PpoWorkspace<Scalar> local;
  PpoWorkspace<Scalar>& w = workspace != nullptr ? *workspace : local;
  typename Mlp<Scalar>::Workspace& ws = w.mlp;
  const SurrogateTerms terms = Surrogate(policy, batch, options, &ws);
  const int n = batch.size();
  const int p = policy.num_params();
  const std::vector<int> bounds = SubBatchBounds(n, num_subbatches);
  const int k = static_cast<int>(bounds.size()) - 1;

  PolicyGradientStats stats;
  stats.num_subbatches = k;
  stats.loss = terms.loss.mean();
  const double eps = options.clip_epsilon;
  for (int i = 0; i < n; ++i) {
    const double r = terms.ratio(i);
    stats.approx_kl += (r - 1.0) - std::log(r);
    stats.clip_fraction += std::abs(r - 1.0) > eps ? 1.0 : 0.0;
    stats.max_ratio_deviation =
        std::max(stats.max_ratio_deviation, std::abs(r - 1.0));
  }
  stats.approx_kl /= n;
  stats.clip_fraction /= n;

  // Each sub-batch's gradient of its share of the mean loss (weights 1/N),
  // scaled by K: the K scaled gradients average to the full gradient.
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(p);
  Eigen::VectorXd sum_sq = Eigen::VectorXd::Zero(p);
  Vector<Scalar>& chunk = w.chunk;
  chunk.resize(p);
  RowMatrix<Scalar>& grad_mean = w.grad_mean;
  const RowMatrix<Scalar>& mean = ws.output();
  for (int j = 0; j < k; ++j) {
    const int begin = bounds[j], rows = bounds[j + 1] - bounds[j];
    const Vector<Scalar> weights =
        (terms.dloss_dlogp.segment(begin, rows) * (static_cast<double>(k) / n))
            .template cast<Scalar>();
    chunk.setZero();
    policy.LogProbBackward(mean.middleRows(begin, rows),
                           batch.actions.middleRows(begin, rows), weights,
                           &grad_mean, chunk.tail(policy.act_dim()));
    policy.mean_net().Backward(&ws, begin, rows, grad_mean,
                               chunk.head(policy.mean_net().num_params()));
    const Eigen::VectorXd g = chunk.template cast<double>();
    sum += g;
    sum_sq += g.cwiseProduct(g);
  }
  stats.gradient = sum / k;
  if (k > 1) {
    stats.variance =
        ((sum_sq - k * stats.gradient.cwiseProduct(stats.gradient)) / (k - 1))
            .cwiseMax(0.0) /
        k;
  } else {
    stats.variance = Eigen::VectorXd::Zero(p);
  }
  return stats;
}

template <typename Scalar>
ValueLoss ValueLossAndGradient(const Mlp<Scalar>& value_net,
                               const RowMatrix<Scalar>& obs,
                               const Vector<Scalar>& returns) {
  typename Mlp<Scalar>::Workspace ws;
  value_net.Forward(obs, &ws);
  const int n = static_cast<int>(obs.rows());
  const Eigen::VectorXd err = ws.output().col(0).template cast<double>() -
                              returns.template cast<double>();
  ValueLoss out;
  out.loss = 0.5 * err.squaredNorm() / n;
  const RowMatrix<Scalar> grad_out = (err / n).template cast<Scalar>();
  Vector<Scalar> grad = Vector<Scalar>::Zero(value_net.num_params());
  value_net.Backward(&ws, 0, n, grad_out, grad);
  out.gradient = grad.template cast<double>();
  return out;
}

template <typename Scalar>
Eigen::VectorXd EntropyBonusGradient(const GaussianPolicy<Scalar>& policy,
                                     double coef) {
  Eigen::VectorXd grad = Eigen::VectorXd::Zero(policy.num_params());
  // H = sum_j log_std_j + const, so d(-coef H)/d log_std_j = -coef.
  grad.tail(policy.act_dim()).setConstant(-coef);
  return grad;
}

void NormalizeAdvantages(std::span<double> advantages) {
  const size_t n = advantages.size();
  if (n == 0) return;
  double mean = 0.0;
  for (double a : advantages) mean += a;
  mean /= n;
  double var = 0.0;
  for (double a : advantages) var += (a - mean) * (a - mean);
  const double std = n > 1 ? std::sqrt(var / (n - 1)) : 0.0;
  for (double& a : advantages) a = (a - mean) / (std + 1e-8);
}

#define SHRINKRL_INSTANTIATE_PPO(Scalar)                                    \
  template PolicyGradientStats PpoPolicyGradient<Scalar>(                   \
      const GaussianPolicy<Scalar>&, const PpoBatch<Scalar>&,               \
      const PpoOptions&, int, PpoWorkspace<Scalar>*);                       \
  template double PpoPolicyLoss<Scalar>(const GaussianPolicy<Scalar>&,      \
                                        const PpoBatch<Scalar>&,            \
                                        const PpoOptions&);                 \
  template ValueLoss ValueLossAndGradient<Scalar>(                          \
      const Mlp<Scalar>&, const RowMatrix<Scalar>&, const Vector<Scalar>&); \
  template Eigen::VectorXd EntropyBonusGradient<Scalar>(                    \
      const GaussianPolicy<Scalar>&, double);

SHRINKRL_INSTANTIATE_PPO(float)
SHRINKRL_INSTANTIATE_PPO(double)

}  // namespace shrinkrl
