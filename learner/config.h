// The training configuration: every flag of docs/design.md §8 with its default,
// the two presets, validation with one-line errors naming the flag, and the
// resolved-config JSON written into the run directory. Plain data.
#ifndef SHRINKRL_LEARNER_CONFIG_H_
#define SHRINKRL_LEARNER_CONFIG_H_

#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/shrinkage.h"

namespace shrinkrl {

enum class Algo { kPpo, kPpoSts, kPpoMbs };
enum class StsHistory { kBatch, kInner };
// Where PPO-MBS starts its imaginary rollouts. kCurrent (the paper's
// Algorithm 1): the iteration's batch goes to the model server first, then
// the rollouts start from its states with the newest model ready. kBuffer
// (the ablation, and this project's order before): imagine first, from the
// whole replay buffer of earlier batches, then forward the batch.
enum class MbsStartStates { kCurrent, kBuffer };

struct TrainConfig {
  std::string env = "hopper";
  Algo algo = Algo::kPpo;
  std::string preset = "paper";
  int64_t steps = 1'000'000;  // Training environment steps (eval excluded).
  uint64_t seed = 0;
  std::string name;          // Run name; default <env>-<algo>-s<seed>.
  std::string out = "runs";  // Parent of run directories.
  bool resume = false;

  // Collection.
  int actors = 1;
  int envs_per_actor = 1;
  int batch_steps = 5000;  // 500 for Reacher unless set.
  int chunk_length = 128;
  double reset_noise = 1.0;
  int max_policy_lag = 0;

  // PPO.
  int inner_iters = 30;  // Passes over the batch per policy iteration.
  int minibatches = 1;   // Gradient steps per pass (cleanrl: 32).
  int subbatches = 16;   // K of the gradient statistics.
  double policy_lr = 3e-4;
  double value_lr = 1e-3;
  bool anneal_lr = false;
  double adam_eps = 1e-8;
  double max_grad_norm = 0.0;  // 0 = off.
  double clip_epsilon = 0.2;
  // The paper's KL-penalty PPO form instead of the clipped surrogate: loss
  // -mean(r A) + kl_coef * mean KL(pi_old || pi), the penalty added after
  // shrinkage (it is deterministic given the batch).
  bool kl_penalty = false;
  double kl_coef = 1.0;
  bool value_clip = false;
  double entropy_coef = 0.0;
  double gamma = 0.99;
  double gae_lambda = 0.95;
  bool normalize_obs = true;
  bool scale_reward = true;
  // CleanRL's choices (preset cleanrl; no flags): scaled rewards clipped to
  // +-reward_clip (0 = off); a truncated episode not bootstrapped (treated
  // as terminated); advantages normalized per minibatch; one gradient-norm
  // clip (max_grad_norm) over policy and value together, the value gradient
  // weighted by value_loss_coef, instead of one clip per network.
  double reward_clip = 0.0;
  bool bootstrap_truncation = true;
  bool minibatch_adv_norm = false;
  bool joint_grad_clip = false;
  double value_loss_coef = 1.0;

  // Shrinkage.
  JsConstant js_c = JsConstant::kWhitened;
  double js_c_scale = 1.0;
  bool js_blockwise = false;
  std::optional<double> fixed_alpha;
  double sts_rho = 0.98;
  StsHistory sts_history = StsHistory::kBatch;
  int mbs_horizon = 30;
  int mbs_imagined_steps = 25000;
  MbsStartStates mbs_start_states = MbsStartStates::kCurrent;
  bool mbs_strict = false;
  bool sync_model = false;

  // Checkpoint every this many iterations (and after the last).
  int checkpoint_every = 1;
  // Besides the newest three, keep the checkpoints (and PPO-MBS model
  // snapshots) of every iteration that is a multiple of this; 0: none.
  // Not in config.json: it decides which files stay, not what is computed.
  int keep_checkpoint_every = 0;

  // Evaluation.
  int64_t eval_every_steps = 50'000;
  int64_t eval_steps = 25'000;

  int inner_steps_per_batch() const { return inner_iters * minibatches; }
};

const char* AlgoName(Algo algo);
const char* StsHistoryName(StsHistory history);
const char* MbsStartStatesName(MbsStartStates start);

// Applies `preset` ("paper" or "cleanrl") to the fields it governs. Call
// before user overrides.
absl::Status ApplyPreset(const std::string& preset, TrainConfig* config);

// Checks every field; the error names the flag (e.g. "--batch-steps must be
// at least 2, got 1").
absl::Status ValidateConfig(const TrainConfig& config);

// The resolved configuration as a JSON object (stable key order).
std::string ConfigToJson(const TrainConfig& config);

// The inverse of ConfigToJson, for tools that read a run's config.json
// (`shrinkrl gradient-study`): `out` keeps its default (it is not stored).
// Only ConfigToJson's own format is accepted: the result must write back
// to exactly `json`. INVALID_ARGUMENT naming `source` and the key or line
// that is missing, unknown or malformed.
absl::StatusOr<TrainConfig> ConfigFromJson(const std::string& json,
                                           const std::string& source);

// `s` as a JSON string literal (quotes and backslashes escaped).
std::string JsonQuote(const std::string& s);

// The run's name if none was given.
std::string DefaultRunName(const TrainConfig& config);

// The model server's seed for a run's seed (the same in one process and
// behind gRPC, so both runs imagine the same rollouts).
uint64_t ModelServerSeed(uint64_t run_seed);

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_CONFIG_H_
