// The learner's outer loop (docs/design.md §3–§6) over two seams, so that the
// same loop runs with every component in one process (in_process.h) and
// with actors and the model server behind gRPC (learner/rpc/):
//
//   for each iteration: publish the policy and collect its batch
//   (BatchSource); for PPO-MBS forward the batch to the model server and
//   imagine rollouts from its states (ModelClient; --mbs-start-states
//   buffer: imagine from earlier batches first, forward after the update);
//   update (Learner); evaluate, log, checkpoint.
//
// It owns the run directory: config.json, provenance.json, metrics.csv,
// inner.csv, eval.csv and checkpoints/ (the newest three are kept, and
// those of config.keep_checkpoint_every).
#ifndef SHRINKRL_LEARNER_TRAINING_LOOP_H_
#define SHRINKRL_LEARNER_TRAINING_LOOP_H_

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/envs/env.h"
#include "common/imagine_types.h"
#include "common/policy_snapshot.h"
#include "common/trajectory.h"
#include "learner/config.h"
#include "learner/evaluator.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

// One on-policy batch and what its collection cost.
struct CollectedBatch {
  // Chunks of admitted versions, by actor id, each actor's chunks in the
  // order it produced them.
  std::vector<TrajectoryChunk> chunks;
  int64_t stale_steps = 0;  // Steps dropped as too old since the last batch.
  double mean_lag = 0.0;    // Mean version lag of the batch's steps.
  int max_lag = 0;
};

class BatchSource {
 public:
  virtual ~BatchSource() = default;
  // Publishes `snapshot` to the actors and returns its batch of at least
  // config.batch_steps steps. CANCELLED when the process is asked to stop.
  virtual absl::StatusOr<CollectedBatch> Collect(
      const PolicySnapshot& snapshot) = 0;
  // Actor state kept in the main checkpoint (in-process actors only).
  virtual void SaveTo(proto::Checkpoint*) const {}
  virtual absl::Status LoadFrom(const proto::Checkpoint&) {
    return absl::OkStatus();
  }
  // The run is over (actors may exit).
  virtual void Finish() {}
};

class ModelClient {
 public:
  virtual ~ModelClient() = default;
  // FAILED_PRECONDITION while no model has been trained; RESOURCE_EXHAUSTED
  // when the server has too many calls in progress. The loop falls back to
  // PPO for the iteration on either (and on an empty answer). Any call may
  // be UNAVAILABLE or DEADLINE_EXCEEDED when the server does not answer:
  // the loop then trains with PPO and checkpoints without model state
  // (ModelServerRef.not_answering) until a later iteration's AddIteration
  // succeeds.
  virtual absl::StatusOr<std::vector<TrajectoryChunk>> Imagine(
      const ImagineRequest& request) = 0;
  // Iteration `iteration`'s real transitions, then its scheduled training.
  virtual absl::Status AddIteration(
      int64_t iteration, const std::vector<TrajectoryChunk>& chunks) = 0;
  virtual absl::StatusOr<ModelServerStatus> Status() = 0;
  // Saves the state belonging to the main checkpoint of `iteration` and
  // records in `main` where it is.
  virtual absl::Status Save(int64_t iteration, proto::Checkpoint* main) = 0;
  // Restores what Save recorded in `main`.
  virtual absl::Status Restore(const proto::Checkpoint& main) = 0;
  // The kinds of file Save writes into the run's checkpoints folder, if
  // any: their unfinished writes are removed at start with the learner's.
  virtual std::vector<std::string> CheckpointKinds() const { return {}; }
};

class LiveTrainingStats;  // learner/live_stats.h

// Runs training to config.steps environment steps from a fresh or resumed
// (config.resume) run directory. `model` is null unless PPO-MBS. Progress
// lines go to `progress` (may be null); each finished iteration is also
// published to `live` (may be null; for --metrics-listen). `recorder` sees
// every evaluation on the evaluator's thread (may be null; --video-every).
absl::Status RunTraining(const TrainConfig& config,
                         std::shared_ptr<const LoadedTask> task,
                         BatchSource& source, ModelClient* model,
                         std::FILE* progress, LiveTrainingStats* live = nullptr,
                         EvalRecorder recorder = nullptr);

// The run directory a config writes: <out>/<name or default name>.
std::string RunDirectory(const TrainConfig& config);

// The environment steps of the run directory's newest readable checkpoint;
// NOT_FOUND when it has none.
absl::StatusOr<int64_t> CheckpointedSteps(const std::string& dir);

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_TRAINING_LOOP_H_
