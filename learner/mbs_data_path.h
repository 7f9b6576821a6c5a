// PPO-MBS's data path in the training loop (docs/design.md §4 "MBS"): each
// iteration's real batch goes to the model server (ModelClient), and the
// imaginary rollouts its ShrinkTarget shrinks towards come back; with no
// model yet, a busy server or one that does not answer, the iteration
// falls back to plain PPO. The order is the paper's (--mbs-start-states
// current: forward, then imagine from the batch's states) or the
// ablation's (buffer: imagine from earlier batches, forward after the
// update). It also keeps the outage bookkeeping: a server that stops
// answering is said once, the run trains on with PPO and checkpoints
// without model state until the server answers again.
//
// Not thread-safe: the training loop's. Progress lines go to `progress`
// (may be null).
#ifndef SHRINKRL_LEARNER_MBS_DATA_PATH_H_
#define SHRINKRL_LEARNER_MBS_DATA_PATH_H_

#include <cstdint>
#include <cstdio>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/policy_snapshot.h"
#include "common/trajectory.h"
#include "learner/config.h"
#include "learner/training_loop.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

class MbsDataPath {
 public:
  // `model` must outlive this.
  MbsDataPath(const TrainConfig& config, ModelClient* model,
              std::FILE* progress);

  // Before the update of `iteration`, whose policy is `snapshot`: forwards
  // `batch` first in the paper's order, then imagines. The rollouts, or
  // nullopt when the iteration falls back to PPO (then ++*fallbacks). An
  // error only for what no fallback covers.
  absl::StatusOr<std::optional<std::vector<TrajectoryChunk>>> BeforeUpdate(
      int64_t iteration, const PolicySnapshot& snapshot,
      const std::vector<TrajectoryChunk>& batch, int64_t* fallbacks);
  // After the update: forwards the batch in the ablation's order.
  absl::Status AfterUpdate(int64_t iteration);
  // The model server's state for `iteration`'s main checkpoint `main`, or,
  // while the server does not answer, the mark that it holds none.
  absl::Status Save(int64_t iteration, proto::Checkpoint* main);

  // Of the last iteration: the model's validation loss (once it has one),
  // the seconds spent forwarding and imagining.
  std::optional<double> model_val_loss() const { return model_val_loss_; }
  double forward_s() const { return forward_s_; }
  double imagine_s() const { return imagine_s_; }
  // A rollout was served in this process: a fallback since is unexpected.
  bool had_model() const { return had_model_; }
  int64_t unexpected_fallbacks() const { return unexpected_fallbacks_; }

 private:
  // Gives the model server the iteration's real transitions (its
  // scheduled training then runs) and reads its status.
  absl::Status Forward(int64_t iteration,
                       const std::vector<TrajectoryChunk>& real);
  // Said once when the server stops answering (with why), once when it
  // answers again.
  void OutageBegins(int64_t iteration, const absl::Status& why);
  void OutageEnds(int64_t iteration);

  const TrainConfig& config_;
  ModelClient* const model_;
  std::FILE* const progress_;
  const bool forward_first_;  // --mbs-start-states current.

  bool down_ = false;           // The server does not answer.
  bool had_model_ = false;      // A rollout was served in this process.
  bool fallback_said_ = false;  // The current unexpected fallback.
  int64_t unexpected_fallbacks_ = 0;
  int64_t transitions_ = 0;            // The model server's last report.
  std::vector<TrajectoryChunk> held_;  // The batch, until AfterUpdate.
  std::optional<double> model_val_loss_;
  double forward_s_ = 0.0;
  double imagine_s_ = 0.0;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_MBS_DATA_PATH_H_
