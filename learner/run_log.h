// The run directory's three CSV logs (docs/design.md §6): metrics.csv (one
// row per policy iteration), inner.csv (one per inner step) and eval.csv
// (one per evaluation). Each column is declared once, in run_log.cc, with
// its name and how its value is made from a row, so that adding a column
// is one line. Not thread-safe: the training loop's.
#ifndef SHRINKRL_LEARNER_RUN_LOG_H_
#define SHRINKRL_LEARNER_RUN_LOG_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "actor/evaluate.h"
#include "learner/learner.h"
#include "learner/run_dir.h"
#include "learner/training_loop.h"

namespace shrinkrl {

// What one metrics.csv row (and its inner.csv rows) is made from.
struct IterationRow {
  int64_t iteration = 0;
  int64_t env_steps = 0;  // After the iteration.
  double wall_s = 0.0;    // Of the run, earlier processes included.
  const IterationStats* stats = nullptr;
  const CollectedBatch* batch = nullptr;  // Its lag statistics.
  std::optional<double> model_val_loss;   // PPO-MBS, once a model exists.
  double collect_s = 0.0;
  double imagine_s = 0.0;
  double update_s = 0.0;
  double model_wait_s = 0.0;
  double eval_s = 0.0;  // 0 without an evaluation.
  // The previous iteration's checkpoint, written after its row.
  std::optional<double> prev_checkpoint_s;
};

// One eval.csv row.
struct EvalRow {
  int64_t iteration = 0;
  int64_t env_steps = 0;
  double wall_s = 0.0;
  EvalResult eval;
};

class RunLog {
 public:
  // Where a resumed run goes on from: its checkpoint's iteration and the
  // first of the evaluations the checkpoint holds as pending.
  struct ResumePoint {
    int64_t iteration = 0;
    std::optional<int64_t> first_pending_eval;
  };

  // Opens the three files of `dir` for appending (writing their headers
  // when new). With `resumed` set, first drops the rows that a killed
  // process wrote past its checkpoint: those of later iterations, and the
  // evaluations from the first pending one on, which the run redoes.
  static absl::StatusOr<std::unique_ptr<RunLog>> Open(
      const std::string& dir, std::optional<ResumePoint> resumed);

  // metrics.csv's row and inner.csv's rows of one iteration.
  absl::Status AppendIteration(const IterationRow& row);
  absl::Status AppendEval(const EvalRow& row);

 private:
  RunLog(std::unique_ptr<CsvWriter> metrics, std::unique_ptr<CsvWriter> inner,
         std::unique_ptr<CsvWriter> evals)
      : metrics_(std::move(metrics)),
        inner_(std::move(inner)),
        evals_(std::move(evals)) {}

  std::unique_ptr<CsvWriter> metrics_, inner_, evals_;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_RUN_LOG_H_
