#include "common/ppo.h"

#include <algorithm>
#include <cmath>

#include "common/check.h"
#include "common/shrinkage.h"

namespace shrinkrl {
namespace {

// Per-sample quantities of the clipped surrogate shared by loss and gradient.
struct SurrogateTerms {
  Eigen::VectorXd ratio;
  Eigen::VectorXd loss;         // Per-sample loss contribution (not averaged).
  Eigen::VectorXd dloss_dlogp;  // d(per-sample loss)/d log pi.
};

// The terms of rows [begin, begin + rows) of `batch`, from one forward pass
// of those rows (kept in `ws` for the backward pass).
template <typename Scalar>
void Surrogate(const GaussianPolicy<Scalar>& policy,
               const PpoBatch<Scalar>& batch, int begin, int rows,
               const PpoOptions& options, typename Mlp<Scalar>::Workspace* ws,
               SurrogateTerms* t) {
  policy.Mean(batch.obs.middleRows(begin, rows), ws);
  const Vector<Scalar> logp =
      policy.LogProb(ws->output(), batch.actions.middleRows(begin, rows));
  const double eps = options.clip_epsilon;
  t->ratio.resize(rows);
  t->loss.resize(rows);
  t->dloss_dlogp.resize(rows);
  for (int i = 0; i < rows; ++i) {
    const double r =
        std::exp(static_cast<double>(logp(i)) -
                 static_cast<double>(batch.old_log_prob(begin + i)));
    const double a = batch.advantages(begin + i);
    const double unclipped = r * a;
    const double clipped =
        options.clipped ? std::clamp(r, 1.0 - eps, 1.0 + eps) * a : unclipped;
    t->ratio(i) = r;
    // min() picks the unclipped term exactly when it does not exceed the
    // clipped one; only then does the sample carry gradient.
    if (unclipped <= clipped) {
      t->loss(i) = -unclipped;
      t->dloss_dlogp(i) = -unclipped;  // d(-r a)/d log pi = -r a.
    } else {
      t->loss(i) = -clipped;
      t->dloss_dlogp(i) = 0.0;
    }
  }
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
  SurrogateTerms terms;
  Surrogate(policy, batch, 0, batch.size(), options, &ws, &terms);
  return terms.loss.mean();
}

template <typename Scalar>
PolicyGradientTasks<Scalar>::PolicyGradientTasks(
    const GaussianPolicy<Scalar>& policy, const PpoBatch<Scalar>& batch,
    const PpoOptions& options, int num_subbatches,
    std::span<PpoWorkspace<Scalar>> workspaces)
    : policy_(policy),
      batch_(batch),
      options_(options),
      workspaces_(workspaces),
      out_(workspaces[0]),
      bounds_(SubBatchBounds(batch.size(), num_subbatches)) {
  SHRINKRL_CHECK(batch.size() > 0, "empty PPO batch");
  out_.sub_gradients.resize(bounds_.size() - 1, policy.num_params());
  out_.row_ratio.resize(batch.size());
  out_.row_loss.resize(batch.size());
}

// Sub-batch j's gradient of its share of the mean loss (weights 1/N),
// scaled by K: the K scaled gradients average to the full gradient. A
// sub-batch goes through the networks in blocks of at most kPpoRowBlock
// rows, so that a block's activations stay in cache.
template <typename Scalar>
void PolicyGradientTasks<Scalar>::RunSubBatch(int j, int worker) {
  PpoWorkspace<Scalar>& w = workspaces_[worker];
  const int n = batch_.size();
  const int k = num_subbatches();
  SurrogateTerms terms;
  Vector<Scalar>& chunk = w.chunk;
  chunk.setZero(policy_.num_params());
  for (int begin = bounds_[j]; begin < bounds_[j + 1]; begin += kPpoRowBlock) {
    const int rows = std::min(kPpoRowBlock, bounds_[j + 1] - begin);
    Surrogate(policy_, batch_, begin, rows, options_, &w.mlp, &terms);
    out_.row_ratio.segment(begin, rows) = terms.ratio;
    out_.row_loss.segment(begin, rows) = terms.loss;
    const Vector<Scalar> weights =
        (terms.dloss_dlogp * (static_cast<double>(k) / n))
            .template cast<Scalar>();
    policy_.LogProbBackward(w.mlp.output(),
                            batch_.actions.middleRows(begin, rows), weights,
                            &w.grad_mean, chunk.tail(policy_.act_dim()));
    policy_.mean_net().Backward(&w.mlp, 0, rows, w.grad_mean,
                                chunk.head(policy_.mean_net().num_params()));
  }
  out_.sub_gradients.row(j) = chunk.template cast<double>().transpose();
}

// The first and second halves of the sub-batches also make the
// cross-fitted null (K even, >= 4).
template <typename Scalar>
PolicyGradientStats PolicyGradientTasks<Scalar>::Finish() const {
  const int n = batch_.size();
  const int k = num_subbatches();
  const int p = policy_.num_params();
  const double eps = options_.clip_epsilon;
  PolicyGradientStats stats;
  stats.num_subbatches = k;
  for (int i = 0; i < n; ++i) {
    const double r = out_.row_ratio(i);
    stats.loss += out_.row_loss(i);
    stats.approx_kl += (r - 1.0) - std::log(r);
    stats.clip_fraction += std::abs(r - 1.0) > eps ? 1.0 : 0.0;
    stats.max_ratio_deviation =
        std::max(stats.max_ratio_deviation, std::abs(r - 1.0));
  }
  SubBatchMoments all(p);
  const bool halves = k >= 4 && k % 2 == 0;
  SubBatchMoments first(halves ? p : 0), second(halves ? p : 0);
  for (int j = 0; j < k; ++j) {
    const Eigen::VectorXd g = out_.sub_gradients.row(j).transpose();
    all.Add(g);
    if (halves) (j < k / 2 ? first : second).Add(g);
  }
  stats.loss /= n;
  stats.approx_kl /= n;
  stats.clip_fraction /= n;
  stats.gradient = all.Mean();
  stats.variance = all.VarianceOfMean();
  if (halves) stats.null_ell = CrossFittedNullEll(first, second);
  return stats;
}

template <typename Scalar>
PolicyGradientStats PpoPolicyGradient(const GaussianPolicy<Scalar>& policy,
                                      const PpoBatch<Scalar>& batch,
                                      const PpoOptions& options,
                                      int num_subbatches,
                                      PpoWorkspace<Scalar>* workspace) {
  PpoWorkspace<Scalar> local;
  PolicyGradientTasks<Scalar> tasks(
      policy, batch, options, num_subbatches,
      std::span<PpoWorkspace<Scalar>>(workspace != nullptr ? workspace : &local,
                                      1));
  for (int j = 0; j < tasks.num_subbatches(); ++j) tasks.RunSubBatch(j, 0);
  return tasks.Finish();
}

template <typename Scalar>
ValueLoss ValueLossAndGradient(const Mlp<Scalar>& value_net,
                               const RowMatrix<Scalar>& obs,
                               const Vector<Scalar>& returns,
                               const Vector<Scalar>* old_values, double clip) {
  typename Mlp<Scalar>::Workspace ws;
  value_net.Forward(obs, &ws);
  const int n = static_cast<int>(obs.rows());
  ValueLoss out;
  RowMatrix<Scalar> grad_out(n, 1);
  for (int i = 0; i < n; ++i) {
    const double v = ws.output()(i, 0);
    const double r = returns(i);
    double err = v - r;
    if (old_values != nullptr && clip > 0.0) {
      const double old = (*old_values)(i);
      const double clipped = old + std::clamp(v - old, -clip, clip);
      // max() picks the clipped error when it is larger; it carries
      // gradient only while V - V_old is inside the clip range.
      if ((clipped - r) * (clipped - r) > err * err) {
        err = std::abs(v - old) < clip ? clipped - r : 0.0;
        out.loss += 0.5 * (clipped - r) * (clipped - r);
        grad_out(i, 0) = static_cast<Scalar>(err / n);
        continue;
      }
    }
    out.loss += 0.5 * err * err;
    grad_out(i, 0) = static_cast<Scalar>(err / n);
  }
  out.loss /= n;
  Vector<Scalar> grad = Vector<Scalar>::Zero(value_net.num_params());
  value_net.Backward(&ws, 0, n, grad_out, grad);
  out.gradient = grad.template cast<double>();
  return out;
}

template <typename Scalar>
KlPenalty KlPenaltyLossAndGradient(const GaussianPolicy<Scalar>& policy,
                                   const RowMatrix<Scalar>& obs,
                                   const RowMatrix<Scalar>& old_mean,
                                   const Vector<Scalar>& old_log_std,
                                   double coef) {
  typename Mlp<Scalar>::Workspace ws;
  policy.Mean(obs, &ws);
  const RowMatrix<Scalar>& mean = ws.output();
  const int n = static_cast<int>(obs.rows()), d = policy.act_dim();
  KlPenalty out;
  out.kl =
      policy.KlFrom(old_mean, old_log_std, mean).template cast<double>().mean();
  // KL = sum_j log(s_j / o_j) + (o_j^2 + (m_old - m)^2) / (2 s_j^2) - 1/2:
  // dKL/dm = (m - m_old) / s^2, dKL/dlog s = 1 - (o^2 + (m_old - m)^2) / s^2.
  const Eigen::ArrayXd inv_var =
      (-2.0 * policy.log_std().template cast<double>().array()).exp();
  const Eigen::ArrayXd old_var =
      (2.0 * old_log_std.template cast<double>().array()).exp();
  RowMatrix<Scalar> grad_mean(n, d);
  Eigen::VectorXd grad_log_std = Eigen::VectorXd::Zero(d);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < d; ++j) {
      const double diff = static_cast<double>(mean(i, j)) - old_mean(i, j);
      grad_mean(i, j) = static_cast<Scalar>(coef * diff * inv_var(j) / n);
      grad_log_std(j) +=
          coef * (1.0 - (old_var(j) + diff * diff) * inv_var(j)) / n;
    }
  }
  Vector<Scalar> grad = Vector<Scalar>::Zero(policy.num_params());
  policy.mean_net().Backward(&ws, 0, n, grad_mean,
                             grad.head(policy.mean_net().num_params()));
  out.gradient = grad.template cast<double>();
  out.gradient.tail(d) = grad_log_std;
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

#define SHRINKRL_INSTANTIATE_PPO(Scalar)                                   \
  template class PolicyGradientTasks<Scalar>;                              \
  template PolicyGradientStats PpoPolicyGradient<Scalar>(                  \
      const GaussianPolicy<Scalar>&, const PpoBatch<Scalar>&,              \
      const PpoOptions&, int, PpoWorkspace<Scalar>*);                      \
  template double PpoPolicyLoss<Scalar>(const GaussianPolicy<Scalar>&,     \
                                        const PpoBatch<Scalar>&,           \
                                        const PpoOptions&);                \
  template ValueLoss ValueLossAndGradient<Scalar>(                         \
      const Mlp<Scalar>&, const RowMatrix<Scalar>&, const Vector<Scalar>&, \
      const Vector<Scalar>*, double);                                      \
  template KlPenalty KlPenaltyLossAndGradient<Scalar>(                     \
      const GaussianPolicy<Scalar>&, const RowMatrix<Scalar>&,             \
      const RowMatrix<Scalar>&, const Vector<Scalar>&, double);            \
  template Eigen::VectorXd EntropyBonusGradient<Scalar>(                   \
      const GaussianPolicy<Scalar>&, double);

SHRINKRL_INSTANTIATE_PPO(float)
SHRINKRL_INSTANTIATE_PPO(double)

}  // namespace shrinkrl
