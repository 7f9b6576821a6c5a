// Evaluation beside training (docs/design.md §4 "Evaluation"): a thread of
// its own, at a lower scheduling priority than the process's other threads,
// evaluates policy snapshots in the order they are submitted while the
// training loop goes on. A job's result is a function of the job alone
// (EvaluatePolicy), so it does not depend on when it runs. Thread-safe.
#ifndef SHRINKRL_LEARNER_EVALUATOR_H_
#define SHRINKRL_LEARNER_EVALUATOR_H_

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "actor/evaluate.h"
#include "common/envs/env.h"
#include "common/policy_snapshot.h"
#include "learner/config.h"

namespace shrinkrl {

// One evaluation: of the policy after `iteration`, with `seed`.
struct EvalJob {
  int64_t iteration = 0;
  int64_t env_steps = 0;  // The run's, after the iteration.
  uint64_t seed = 0;
  PolicySnapshot policy;
};

struct FinishedEval {
  EvalJob job;
  absl::StatusOr<EvalResult> result;
};

// Called on the evaluator's thread after each job's evaluation (e.g. to
// record a video of its policy: `--video-every`); it cannot change what an
// evaluation computes.
using EvalRecorder = std::function<void(const EvalJob& job)>;
// The recorder of a run on `task` (null: none), made where rendering is
// linked in (deploy/render/eval_video.h).
using EvalRecorderFactory = std::function<EvalRecorder(
    std::shared_ptr<const LoadedTask> task, const TrainConfig& config)>;

class BackgroundEvaluator {
 public:
  // Each job runs `eval_steps` steps of `task`. Submit blocks while
  // `max_unfinished` (>= 1) jobs are unfinished. `recorder` may be null.
  BackgroundEvaluator(std::shared_ptr<const LoadedTask> task,
                      int64_t eval_steps, int max_unfinished = 2,
                      EvalRecorder recorder = nullptr);
  // Finishes the running job; drops the queued ones.
  ~BackgroundEvaluator();

  // Queues `job`; returns the seconds it waited for room.
  double Submit(EvalJob job);
  // The finished jobs not yet taken, in submission order; with `wait_all`,
  // first waits until every submitted job has finished, and puts the
  // seconds it waited in *waited (may be null; 0 without `wait_all`).
  std::vector<FinishedEval> Take(bool wait_all, double* waited = nullptr);
  // The jobs submitted and not yet taken, finished or not, in submission
  // order: what a checkpoint keeps so that a resumed run redoes them.
  std::vector<EvalJob> NotTaken() const;

 private:
  void Run();
  bool HasRoom() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return queued_.size() < max_unfinished_;
  }
  bool AllFinished() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return queued_.empty();
  }
  bool HasWork() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return stop_ || !queued_.empty();
  }

  const std::shared_ptr<const LoadedTask> task_;
  const int64_t eval_steps_;
  const size_t max_unfinished_;
  const EvalRecorder recorder_;
  mutable absl::Mutex mu_;
  std::deque<EvalJob> queued_ ABSL_GUARDED_BY(mu_);  // Front: running.
  std::vector<FinishedEval> finished_ ABSL_GUARDED_BY(mu_);
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;  // Last: starts once the members above exist.
};

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_EVALUATOR_H_
