// What the learner's --metrics-listen shows of the training loop: the loop
// publishes one IterationReport per finished iteration into LiveTrainingStats
// (RunTraining's `live`), and AddTrainingMetrics exposes its latest state.
// TimedModelClient times the calls of any ModelClient (the model server's).
//
// Thread-safety: LiveTrainingStats and TimedModelClient's histograms are
// safe to read from the metrics thread while the loop writes; the wrapped
// ModelClient is called as the loop calls it (one thread).
#ifndef SHRINKRL_LEARNER_LIVE_STATS_H_
#define SHRINKRL_LEARNER_LIVE_STATS_H_

#include <cstdint>
#include <optional>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "common/metrics.h"
#include "learner/training_loop.h"

namespace shrinkrl {

// One finished iteration, as the loop saw it.
struct IterationReport {
  int64_t iteration = 0;          // 0-based index of the iteration.
  int64_t env_steps = 0;          // The run's environment steps after it.
  double steps_per_second = 0.0;  // This process's, as in the progress line.
  std::optional<double> train_return;  // Unset: no episode finished.
  std::optional<double> eval_return;   // Unset: not evaluated this time.
  std::optional<double> alpha;         // PPO-STS / PPO-MBS only.
  std::optional<double> ell_over_p;
  std::optional<double> ell_null_over_p;  // The cross-fitted null's ℓ̂/p.
  std::optional<double> model_val_loss;   // Unset without a trained model.
  bool fallback = false;                  // PPO-MBS fell back to PPO.
  int64_t imagined_steps = 0;
  double imagine_seconds = 0.0;
};

// The latest state: unset optionals of a report keep the last value seen.
struct TrainingState {
  bool any = false;        // A report arrived.
  int64_t iterations = 0;  // Iterations of the run finished.
  int64_t env_steps = 0;
  double steps_per_second = 0.0;
  std::optional<double> train_return, eval_return, alpha, ell_over_p,
      ell_null_over_p, model_val_loss;
  int64_t fallbacks = 0;                   // This process's.
  int64_t imagined_steps = 0;              // This process's.
  double imagined_steps_per_second = 0.0;  // The last imagining's rate.
};

class LiveTrainingStats {
 public:
  void Publish(const IterationReport& report) ABSL_LOCKS_EXCLUDED(mu_);
  // nullopt before the first report.
  std::optional<TrainingState> Read() const ABSL_LOCKS_EXCLUDED(mu_);

 private:
  mutable absl::Mutex mu_;
  bool any_ ABSL_GUARDED_BY(mu_) = false;
  TrainingState state_ ABSL_GUARDED_BY(mu_);
};

// shrinkrl_learner_* families of the training loop (docs/deploy.md).
void AddTrainingMetrics(metrics::Registry* registry,
                        const LiveTrainingStats* stats);

// A ModelClient that forwards to `inner` (not owned) and records each call's
// wall time by method; AddMetrics exposes them as
// shrinkrl_learner_model_server_call_seconds{method=...}.
class TimedModelClient final : public ModelClient {
 public:
  explicit TimedModelClient(ModelClient* inner);
  void AddMetrics(metrics::Registry* registry) const;

  absl::StatusOr<std::vector<TrajectoryChunk>> Imagine(
      const ImagineRequest& request) override;
  absl::Status AddIteration(
      int64_t iteration, const std::vector<TrajectoryChunk>& chunks) override;
  absl::StatusOr<ModelServerStatus> Status() override;
  absl::Status Save(int64_t iteration, proto::Checkpoint* main) override;
  absl::Status Restore(const proto::Checkpoint& main) override;

 private:
  enum Method { kImagine, kAddIteration, kStatus, kSave, kRestore, kMethods };
  // Runs `call`, timing it into method's histogram.
  template <typename F>
  auto Timed(Method method, F call);

  ModelClient* const inner_;
  metrics::Histogram seconds_[kMethods];
};

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_LIVE_STATS_H_
