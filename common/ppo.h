// PPO losses and their gradients with respect to every parameter, and the
// sub-batch gradient statistics the James–Stein shrinkage needs
// (docs/design.md §4 "Inner loop").
//
// Loss convention: everything here is a loss to MINIMIZE (the negated PPO
// objective), and every gradient is d(loss)/d(flat parameters) in the
// layout of GaussianPolicy / Mlp. Reductions are in double. Free functions;
// thread-safe as long as the networks are not modified concurrently.
#ifndef SHRINKRL_COMMON_PPO_H_
#define SHRINKRL_COMMON_PPO_H_

#include <Eigen/Dense>
#include <optional>
#include <span>
#include <vector>

#include "common/gaussian_policy.h"
#include "common/mlp.h"

namespace shrinkrl {

// One on-policy batch as the loss sees it. Rows are samples, in the batch
// order (actor, env, step), so contiguous sub-batches are contiguous rows.
template <typename Scalar>
struct PpoBatch {
  RowMatrix<Scalar> obs;        // N x obs_dim, already normalized.
  RowMatrix<Scalar> actions;    // N x act_dim, the unclipped samples.
  Vector<Scalar> old_log_prob;  // N, log pi_old(a | s) recorded by the actor.
  Vector<Scalar> advantages;    // N, already normalized.
  int size() const { return static_cast<int>(obs.rows()); }
};

struct PpoOptions {
  double clip_epsilon = 0.2;
  // false: the paper's KL-penalty form — the surrogate is the plain
  // -mean(r A) and the penalty lambda * KL(pi_old || pi) is a separate,
  // deterministic term (KlPenaltyLossAndGradient) added after shrinkage.
  bool clipped = true;
};

// The full-batch gradient and the diagonal variance of that estimate.
struct PolicyGradientStats {
  // g_c: d(clipped surrogate loss)/d(policy params), exactly the full-batch
  // gradient (the mean of the weighted sub-batch gradients).
  Eigen::VectorXd gradient;
  // diag Q̂: the sample variance (K - 1 denominator) of the K weighted
  // sub-batch gradients, divided by K — the variance of their mean.
  Eigen::VectorXd variance;
  int num_subbatches = 0;
  // ℓ̂_null (CrossFittedNullEll) of the first K/2 sub-batches against the
  // last K/2, each half with its own Q̂; unset unless K is even and >= 4.
  std::optional<double> null_ell;
  double loss = 0.0;           // Clipped surrogate loss (mean over the batch).
  double approx_kl = 0.0;      // mean((r - 1) - log r).
  double clip_fraction = 0.0;  // Fraction of samples with |r - 1| > eps.
  double max_ratio_deviation = 0.0;  // max |r - 1|.
};

// Scratch buffers of PpoPolicyGradient, reused across calls so the inner
// loop allocates nothing (a fresh 5 000-row batch workspace costs more in
// page faults than the arithmetic).
template <typename Scalar>
struct PpoWorkspace {
  typename Mlp<Scalar>::Workspace mlp;
  RowMatrix<Scalar> grad_mean;
  Vector<Scalar> chunk;
  // A PolicyGradientTasks call's outputs, kept in its first workspace.
  RowMatrix<double> sub_gradients;  // K x P.
  Eigen::VectorXd row_ratio, row_loss;
};

// PpoPolicyGradient runs a sub-batch through the networks in blocks of at
// most this many rows: a block's activations (1 024 x 64 floats per layer)
// stay in the core's L2 cache, and its products stay large enough for the
// BLAS (common/gemm.h). On the 2-vCPU Xeon of docs/PERFORMANCE.md this made
// the 25 000-row gradient about 1.5x faster than one pass over all rows.
inline constexpr int kPpoRowBlock = 1024;

// Start offsets of `k` contiguous, near-equal pieces of `n` rows, plus n at
// the end (k + 1 entries). Uses min(k, n) pieces (at least 1).
std::vector<int> SubBatchBounds(int n, int k);

// Clipped-surrogate loss L = -mean_i min(r_i A_i, clip(r_i, 1-eps, 1+eps) A_i)
// with r_i = exp(log pi(a_i|s_i) - old_log_prob_i), its gradient, and the
// sub-batch statistics: one forward and one backward pass per row block of
// each sub-batch (contiguous rows), sub-batch k weighted by K * n_k / N so
// the K weighted gradients average to the full-batch gradient exactly.
// `workspace` may be null.
template <typename Scalar>
PolicyGradientStats PpoPolicyGradient(
    const GaussianPolicy<Scalar>& policy, const PpoBatch<Scalar>& batch,
    const PpoOptions& options, int num_subbatches,
    PpoWorkspace<Scalar>* workspace = nullptr);

// PpoPolicyGradient in pieces, for a ForkJoinPool (common/fork_join_pool.h):
// RunSubBatch(j, w) computes sub-batch j with workspaces[w]; Finish() then
// reduces the pieces in sub-batch and row order, so the result is
// PpoPolicyGradient's bit for bit however the sub-batches were spread.
// RunSubBatch is thread-safe for distinct j and w. The policy, batch and
// workspaces must outlive the object and stay unchanged until Finish.
template <typename Scalar>
class PolicyGradientTasks {
 public:
  PolicyGradientTasks(const GaussianPolicy<Scalar>& policy,
                      const PpoBatch<Scalar>& batch, const PpoOptions& options,
                      int num_subbatches,
                      std::span<PpoWorkspace<Scalar>> workspaces);
  int num_subbatches() const { return static_cast<int>(bounds_.size()) - 1; }
  void RunSubBatch(int j, int worker);
  PolicyGradientStats Finish() const;

 private:
  const GaussianPolicy<Scalar>& policy_;
  const PpoBatch<Scalar>& batch_;
  const PpoOptions options_;
  const std::span<PpoWorkspace<Scalar>> workspaces_;
  PpoWorkspace<Scalar>& out_;  // workspaces_[0]: the pieces.
  const std::vector<int> bounds_;
};

// Only the clipped-surrogate loss (for finite differences and diagnostics).
template <typename Scalar>
double PpoPolicyLoss(const GaussianPolicy<Scalar>& policy,
                     const PpoBatch<Scalar>& batch, const PpoOptions& options);

struct ValueLoss {
  double loss = 0.0;         // 0.5 * mean (V(s) - R)^2, or its clipped form.
  Eigen::VectorXd gradient;  // d loss / d value-net params
};

// 0.5 * mean (V(s) - R)^2. With `old_values` (the values before this
// batch's updates) and clip > 0, the clipped form of PPO implementations:
// 0.5 * mean max((V - R)^2, (V_old + clip(V - V_old, -clip, clip) - R)^2).
template <typename Scalar>
ValueLoss ValueLossAndGradient(const Mlp<Scalar>& value_net,
                               const RowMatrix<Scalar>& obs,
                               const Vector<Scalar>& returns,
                               const Vector<Scalar>* old_values = nullptr,
                               double clip = 0.0);

struct KlPenalty {
  double kl = 0.0;           // mean KL(pi_old || pi) over the batch.
  Eigen::VectorXd gradient;  // d (coef * kl) / d policy params.
};

// The KL-penalty term of the paper's PPO form, coef * mean_i KL(pi_old(.|s_i)
// || pi(.|s_i)), for behaviour means `old_mean` (N x act) and `old_log_std`.
template <typename Scalar>
KlPenalty KlPenaltyLossAndGradient(const GaussianPolicy<Scalar>& policy,
                                   const RowMatrix<Scalar>& obs,
                                   const RowMatrix<Scalar>& old_mean,
                                   const Vector<Scalar>& old_log_std,
                                   double coef);

// Gradient of the entropy-bonus loss term -coef * H(pi): a deterministic
// term, added after the shrinkage combination. Nonzero on log_std only.
template <typename Scalar>
Eigen::VectorXd EntropyBonusGradient(const GaussianPolicy<Scalar>& policy,
                                     double coef);

// (A - mean(A)) / (std(A) + 1e-8) over the whole batch, std with the N - 1
// denominator (as PyTorch's Tensor.std).
void NormalizeAdvantages(std::span<double> advantages);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_PPO_H_
