// The learner's logic without transport (docs/design.md §3–§4): turns one
// on-policy batch of trajectory chunks (plus, for PPO-MBS, the imaginary
// chunks of the same version) into the next policy version. It is the only
// writer of the policy and value parameters and of the normalizers.
//
// Not thread-safe: one thread drives a Learner.
#ifndef SHRINKRL_LEARNER_LEARNER_H_
#define SHRINKRL_LEARNER_LEARNER_H_

#include <map>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/adam.h"
#include "common/envs/env.h"
#include "common/fork_join_pool.h"
#include "common/gaussian_policy.h"
#include "common/grad_smoother.h"
#include "common/mlp.h"
#include "common/normalizer.h"
#include "common/policy_snapshot.h"
#include "common/ppo.h"
#include "common/shrinkage.h"
#include "common/trajectory.h"
#include "learner/config.h"
#include "learner/shrink_target.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

// The James–Stein diagnostics of one inner step (docs/design.md §4).
struct ShrinkStep {
  // The JS statistics (ell_over_p, js_c, p_tilde, alpha0, the clamps) were
  // computed; false with --fixed-alpha, where they are not measured.
  bool measured = true;
  double alpha = 1.0;
  double ell_over_p = 0.0;
  double js_c = 0.0;
  double p_tilde = 0.0;
  double alpha0 = 1.0;
  // ℓ̂_null/p, the cross-fitted null of g_c (common/shrinkage.h
  // CrossFittedNullEll); unset when not measured (--fixed-alpha, or K odd
  // or < 4).
  std::optional<double> ell_null_over_p = std::nullopt;
  double clamped_low = 0.0;  // 1 when alpha+ hit 0 (a fraction, blockwise).
  double clamped_high = 0.0;
  double relative_change = 0.0;  // ||g_hat - g_c|| / ||g_c||
  double distance = 0.0;         // ||g_c - t||
};

// One inner step, for the per-inner-step debug CSV.
struct InnerStepStats {
  std::optional<ShrinkStep> shrink;  // Unset without a target.
  double approx_kl = 0.0;
  double clip_frac = 0.0;
  double policy_loss = 0.0;
  double value_loss = 0.0;
};

// What one policy iteration did; averages are over its inner steps.
struct IterationStats {
  int64_t version = 0;  // The version the batch was collected with.
  int batch_steps = 0;
  int imagined_steps = 0;
  bool fallback = false;  // MBS without imaginary data: plain PPO.
  // The update made a parameter or a normalizer statistic non-finite and
  // was undone: the new version has the old version's parameters.
  bool skipped = false;
  // JS diagnostics (means over inner steps that shrank; unset when no inner
  // step had a target, e.g. PPO, STS without history, MBS fallback).
  std::optional<double> alpha, ell_over_p, js_c, p_tilde, alpha0,
      clamped_low_frac, clamped_high_frac, relative_change, distance;
  // Mean ℓ̂_null/p over the inner steps that measured it (those that
  // measured the JS statistics, with K even and >= 4).
  std::optional<double> ell_null_over_p;
  double approx_kl = 0.0;  // Means over inner steps, before each step.
  double clip_frac = 0.0;
  double ratio_dev_first = 0.0;  // max |r - 1| at inner step 0.
  double clip_frac_first = 0.0;  // clip fraction at inner step 0.
  double value_loss = 0.0;
  double entropy = 0.0;
  double policy_loss = 0.0;
  double train_return = 0.0;  // Mean return of episodes ending in the batch.
  int train_episodes = 0;
  std::vector<InnerStepStats> inner;  // Every inner step, in order.
};

// What inner step 0 of an update would compute from a batch, for the
// gradient study (issue 14; docs/training.md "The gradient study").
struct GradientProbe {
  // g_c of inner step 0 (the full batch, or its first shuffled minibatch),
  // with its diagonal Q̂ from the K sub-batches.
  PolicyGradientStats stats;
  // The target inner step 0 shrinks towards: the PPO-STS smoother's (when
  // it has history) or, for PPO-MBS, the gradient of the imaginary chunks;
  // unset otherwise.
  std::optional<Eigen::VectorXd> target;
};

// The learner state of a learner checkpoint: its LearnerState, or the
// blobs that commit ccfa45b and before wrote instead. INVALID_ARGUMENT
// naming what is missing or malformed.
absl::StatusOr<proto::LearnerState> LearnerStateOf(
    const proto::Checkpoint& checkpoint);

class Learner {
 public:
  static absl::StatusOr<std::unique_ptr<Learner>> Create(
      const TrainConfig& config, std::shared_ptr<const LoadedTask> task);

  // The current version's policy (what actors must act with).
  PolicySnapshot Snapshot() const;
  int64_t version() const { return version_; }
  // Read-only view of the PPO-STS gradient history (tests, diagnostics).
  const GradientSmoother& sts_history() const { return smoother_; }

  // One policy iteration. `batch`: chunks of the current version (the
  // caller filtered stale ones); `imagined`: the imaginary chunks for
  // PPO-MBS, or null when the model server had none (fallback). Chunks must
  // have passed ValidateChunk. An update that leaves any parameter or
  // normalizer statistic non-finite is undone (stats.skipped) rather than
  // published, so no snapshot or checkpoint ever holds a NaN or an Inf.
  absl::StatusOr<IterationStats> Update(
      std::vector<TrajectoryChunk> batch,
      const std::vector<TrajectoryChunk>* imagined);

  // What inner step 0 of Update(batch, imagined) would compute, with this
  // version's frozen value net, observation normalizer and STS history.
  // Runs on a copy, so this learner does not change: the copy's reward
  // scaler sees the batch as Update's would. Errors as Update's.
  absl::StatusOr<GradientProbe> ProbeFirstInnerStep(
      std::vector<TrajectoryChunk> batch,
      const std::vector<TrajectoryChunk>* imagined) const;

  // Combines g_c (in `stats`) with `target` into `combined` as Update does:
  // James–Stein with the config's --js-c, --js-c-scale and --js-blockwise,
  // or the config's --fixed-alpha.
  ShrinkStep Shrink(const PolicyGradientStats& stats,
                    const Eigen::VectorXd& target,
                    Eigen::VectorXd* combined) const;

  // Full state for checkpoints (parameters, Adam, normalizers, STS history,
  // reward-scaler streams, version).
  void SaveTo(proto::Checkpoint* checkpoint) const;
  absl::Status LoadFrom(const proto::Checkpoint& checkpoint);

 private:
  struct Prepared;  // A flattened batch with advantages.

  Learner(const TrainConfig& config, std::shared_ptr<const LoadedTask> task);
  Learner(const Learner&) = default;  // For Update's undo.
  Learner& operator=(const Learner&) = default;

  absl::StatusOr<IterationStats> UpdateOrPoison(
      std::vector<TrajectoryChunk> batch,
      const std::vector<TrajectoryChunk>* imagined);
  // Every parameter and normalizer statistic is finite.
  bool AllFinite() const;

  Prepared Prepare(const std::vector<TrajectoryChunk>& chunks,
                   bool update_reward_scaler, const Prepared* real);
  // Scales the batch's `rewards` (in chunk order) by the running std of the
  // discounted return (updating it with `update_reward_scaler`), then
  // clips them, as the config says.
  void ShapeRewards(const std::vector<TrajectoryChunk>& chunks,
                    bool update_reward_scaler, std::vector<double>& rewards);
  // The clipped surrogate, or the plain one under --ppo-form kl.
  PpoOptions ppo_options() const;
  // The algorithm's shrinkage target for one update on `real` (PPO-MBS:
  // from `imagined`, recording imagined_steps or the fallback in `*out`
  // when given).
  std::unique_ptr<ShrinkTarget> MakeTarget(
      const Prepared& real, const std::vector<TrajectoryChunk>* imagined,
      IterationStats* out);
  // One inner step's policy gradient (with its sub-batch statistics) and
  // value loss on `view`, spread over the pool: the value loss is one task
  // beside the sub-batches', and each is what one thread computes, bit for
  // bit (PolicyGradientTasks).
  PolicyGradientStats StepGradients(const Prepared& view, const PpoOptions& ppo,
                                    ValueLoss* value);
  // Refuses an empty batch or chunks of versions outside the lag window;
  // orders the chunks by (actor, env).
  absl::Status CheckAndOrder(std::vector<TrajectoryChunk>& batch) const;
  // The epoch's minibatch permutation (with --minibatches > 1).
  void ShuffleForEpoch(std::vector<int>& order);
  // Minibatch m of the epoch's `order` (in `*sub`), or `real` itself.
  const Prepared& Minibatch(const Prepared& real, const std::vector<int>& order,
                            int m, Prepared* sub) const;

  TrainConfig config_;
  std::shared_ptr<const LoadedTask> task_;
  GaussianPolicy<float> policy_;
  Mlp<float> value_;
  Adam policy_adam_;
  Adam value_adam_;
  RunningNormalizer obs_normalizer_;
  RunningNormalizer return_normalizer_;  // Of the discounted return.
  GradientSmoother smoother_;
  // Discounted return so far per (actor, env) stream, for reward scaling.
  std::map<std::pair<int, int>, double> stream_returns_;
  Rng rng_;  // Minibatch shuffling.
  int64_t version_ = 0;
  // The update's threads, shared by the copies Update makes to undo.
  std::shared_ptr<ForkJoinPool> pool_;
  std::vector<PpoWorkspace<float>> workspaces_;  // One per worker.
  // Parameter tensors of the policy, small ones merged (--js-blockwise).
  std::vector<ShrinkageBlock> blocks_;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_LEARNER_H_
