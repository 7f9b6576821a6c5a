// The model server's logic without a transport (docs/design.md §1, §4 "MBS"):
// it owns the replay buffer of real transitions, trains the dynamics model on
// the paper's schedule (in a background thread, or inline in sync mode) and
// answers Imagine requests with short rollouts of the latest finished model
// under a given policy snapshot. The gRPC service and `--in-process` mode
// wrap this class.
//
// Thread-safety: AddTransitions, Imagine and Status may be called from any
// thread at any time. OnPolicyIteration, WaitForTraining, ToCheckpoint and
// FromCheckpoint are control calls of the one learner; they are serialized
// among themselves and may block while a training finishes.
#ifndef SHRINKRL_MODEL_SERVER_MODEL_SERVER_H_
#define SHRINKRL_MODEL_SERVER_MODEL_SERVER_H_

#include <Eigen/Dense>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "common/envs/env.h"
#include "common/fork_join_pool.h"
#include "common/imagine_types.h"
#include "common/normalizer.h"
#include "common/policy_snapshot.h"
#include "common/random.h"
#include "common/trajectory.h"
#include "model_server/dynamics_ensemble.h"
#include "model_server/dynamics_model.h"
#include "model_server/replay_buffer.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

struct ModelServerOptions {
  int buffer_capacity = 50'000;
  double validation_fraction = 0.25;  // Train:validation = 3:1.
  // Policy iterations i with i % train_every == 0 train the model; those with
  // i % reset_every == 0 first reset its parameters and normalization
  // (reset_every must be a multiple of train_every).
  int train_every = 5;
  int reset_every = 15;
  int train_subset = 25'000;  // Training transitions drawn per training.
  int epochs = 10;
  int batch_size = 512;
  DynamicsModelOptions model;
  // One member: the single model. More: an ensemble whose members train in
  // parallel (on up to as many threads as the machine has cores).
  DynamicsEnsembleOptions ensemble;
  // Train inline in OnPolicyIteration (deterministic runs, --in-process).
  bool sync_model = false;
  uint64_t seed = 0;
};

class ModelServer {
 public:
  // Errors name the option that is out of range.
  static absl::StatusOr<std::unique_ptr<ModelServer>> Create(
      std::shared_ptr<const LoadedTask> task,
      const ModelServerOptions& options);
  // Waits for a training in flight.
  ~ModelServer();
  ModelServer(const ModelServer&) = delete;
  ModelServer& operator=(const ModelServer&) = delete;

  // Adds a real chunk's transitions to the replay buffer (actions clipped
  // to the task's range). A chunk of another task or of the wrong shape is
  // INVALID_ARGUMENT and changes nothing.
  absl::Status AddTransitions(const TrajectoryChunk& chunk)
      ABSL_LOCKS_EXCLUDED(mu_);

  // Called once after each policy iteration (0, 1, 2, ... — strictly
  // increasing) once its transitions were added. Starts the scheduled
  // training, if any, from the buffer as it is now; the previous model is
  // served until it finishes. In sync mode the training has finished when
  // this returns. An iteration that schedules a training first waits for
  // an earlier one still in flight; one that schedules none leaves it
  // running. A scheduled training with no training or validation data is
  // skipped.
  // With `before`, the state as it is before this call's schedule runs is
  // written there (with the iteration marked pending), so that a checkpoint
  // need not wait for the training it starts: Restore of it re-runs the
  // same training. While an earlier training is in flight, that is the
  // state from before that training, with its iteration pending: Restore
  // re-runs it on the restored buffer (the same data only if nothing was
  // added since; background mode promises no exact resume). The replay
  // buffer, which no schedule changes, is left out (on Humanoid it is
  // hundreds of MB): CompleteState completes the state when a checkpoint
  // is taken.
  absl::Status OnPolicyIteration(int64_t iteration,
                                 proto::Checkpoint* before = nullptr)
      ABSL_LOCKS_EXCLUDED(control_mu_, mu_);
  // Makes the newest `before` of OnPolicyIteration a whole state: adds the
  // replay buffer while the training it awaits is still in flight, and
  // otherwise replaces it by the state as it is now (nothing pending).
  // FAILED_PRECONDITION (and `before` unchanged) unless the buffer is still
  // as it was then: no transition added, no other iteration and no restore
  // since.
  // `buffer_from` as in ToCheckpoint.
  absl::Status CompleteState(proto::Checkpoint* before,
                             int64_t buffer_from = 0) const
      ABSL_LOCKS_EXCLUDED(mu_);
  // Blocks until no training is in flight.
  void WaitForTraining() ABSL_LOCKS_EXCLUDED(control_mu_);

  // Imaginary rollouts of the served model under the request's policy, from
  // start states drawn uniformly from the buffer's real states (the newest
  // request.start_from_newest, when set) with episode time <=
  // max_episode_steps - horizon (Reacher: episode time 0). Actions
  // are sampled on the normalized observation prefix and clipped for the
  // model and the reward; chunks store the unclipped samples and their
  // log-probs. A rollout ends terminated when done(s') fires (no bootstrap)
  // and truncated at its horizon (bootstrap); one whose predicted state is
  // not finite ends truncated before that step (and is left out if that was
  // its first step). Chunks have actor_id -1 and
  // env_index = rollout index; episode_return/length are the rollout's own.
  // FAILED_PRECONDITION while no model has finished training (or no state
  // qualifies as a start); INVALID_ARGUMENT for a request that does not fit
  // the task. With an ensemble of several elites, each rollout's step is
  // predicted by an elite drawn from the request's stream. Deterministic
  // for a seed and a model version.
  absl::StatusOr<std::vector<TrajectoryChunk>> Imagine(
      const ImagineRequest& request) const ABSL_LOCKS_EXCLUDED(mu_);

  ModelServerStatus Status() const ABSL_LOCKS_EXCLUDED(mu_);

  // The whole state (buffer and split, training and served models with
  // Adam moments and statistics, RNG, schedule counters) after waiting for
  // a training in flight, so a restored server continues exactly. With
  // `buffer_from`, only the buffer's transitions from that global index on
  // (ReplayBuffer::ToCheckpoint): what ModelStateFiles has not yet written.
  void ToCheckpoint(proto::Checkpoint* checkpoint, int64_t buffer_from = 0)
      ABSL_LOCKS_EXCLUDED(control_mu_, mu_);
  // Replaces the state by a checkpoint of a server of the same task and
  // model shape; on any error (another task, shapes, missing or corrupt
  // entries) nothing changes.
  absl::Status FromCheckpoint(const proto::Checkpoint& checkpoint)
      ABSL_LOCKS_EXCLUDED(control_mu_, mu_);
  // The checkpoint's replay buffer and RNG (its models left out), and then
  // a fresh model of this server's options trained on it at once, in this
  // thread, as a reset training would (`shrinkrl gradient-study
  // --retrain-dynamics`: another model on the same data). Errors as
  // FromCheckpoint's, and FAILED_PRECONDITION for a buffer with nothing to
  // train on; on error nothing changes.
  absl::Status TrainFresh(const proto::Checkpoint& checkpoint)
      ABSL_LOCKS_EXCLUDED(control_mu_, mu_);
  // FromCheckpoint, then the pending iteration's schedule if the checkpoint
  // came from OnPolicyIteration's `before` (in sync mode it has trained when
  // this returns).
  absl::Status Restore(const proto::Checkpoint& checkpoint)
      ABSL_LOCKS_EXCLUDED(control_mu_, mu_);

  const TaskSpec& spec() const { return task_->spec(); }
  const ModelServerOptions& options() const { return options_; }

 private:
  using Model = DynamicsEnsemble<float>;

  // Everything one training needs, detached from the buffer so that the
  // buffer may change while it runs.
  struct TrainingJob {
    std::unique_ptr<Model> model;
    RowMatrix<float> train_inputs, train_targets, val_inputs, val_targets;
    Rng rng;
  };

  ModelServer(std::shared_ptr<const LoadedTask> task,
              const ModelServerOptions& options);

  // Builds the scheduled job; nullopt when there is too little data.
  std::optional<TrainingJob> PrepareJob(bool reset)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void RunJob(TrainingJob job) ABSL_LOCKS_EXCLUDED(mu_);
  void JoinTrainer() ABSL_EXCLUSIVE_LOCKS_REQUIRED(control_mu_);
  // Imagine's first step: the served model, and a start state (a row of
  // *states each) with its episode step drawn from the buffer by `rng`.
  // FAILED_PRECONDITION when there is no model or no admissible state.
  absl::StatusOr<std::shared_ptr<const Model>> DrawStartStates(
      const ImagineRequest& request, int max_start_step, Rng& rng,
      RowMatrix<double>* states, std::vector<int>* start_steps) const
      ABSL_LOCKS_EXCLUDED(mu_);
  // The kind, the absence of legacy blobs and the task of a checkpoint.
  absl::Status CheckHeader(const proto::Checkpoint& checkpoint) const;
  void WriteStateLocked(proto::Checkpoint* checkpoint, bool with_buffer = true,
                        int64_t buffer_from = 0) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const std::shared_ptr<const LoadedTask> task_;
  const ModelServerOptions options_;
  // The ensemble members' threads (null for one member); the one job in
  // flight uses it.
  const std::unique_ptr<ForkJoinPool> pool_;

  absl::Mutex control_mu_;
  std::thread trainer_ ABSL_GUARDED_BY(control_mu_);

  mutable absl::Mutex mu_ ABSL_ACQUIRED_AFTER(control_mu_);
  ReplayBuffer buffer_ ABSL_GUARDED_BY(mu_);
  Rng rng_ ABSL_GUARDED_BY(mu_);
  // The model being trained; null while a job owns it (and before the
  // first training).
  std::unique_ptr<Model> training_model_ ABSL_GUARDED_BY(mu_);
  bool in_flight_ ABSL_GUARDED_BY(mu_) = false;
  // In background mode, the state from before the training in flight
  // (without the buffer, its iteration pending).
  proto::Checkpoint in_flight_before_ ABSL_GUARDED_BY(mu_);
  // The model Imagine uses: a copy of the last finished training.
  std::shared_ptr<const Model> served_ ABSL_GUARDED_BY(mu_);
  int64_t model_version_ ABSL_GUARDED_BY(mu_) = 0;
  DynamicsTrainingResult last_result_ ABSL_GUARDED_BY(mu_);
  int64_t last_iteration_ ABSL_GUARDED_BY(mu_) = -1;
  int64_t trainings_skipped_ ABSL_GUARDED_BY(mu_) = 0;
  // The newest `before`'s iteration and buffer_.total_added() then (-1:
  // none, or a restore came since), for CompleteState.
  int64_t before_iteration_ ABSL_GUARDED_BY(mu_) = -1;
  int64_t before_pending_ ABSL_GUARDED_BY(mu_) = -1;  // Its pending iteration.
  int64_t before_added_ ABSL_GUARDED_BY(mu_) = -1;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_MODEL_SERVER_MODEL_SERVER_H_
