// The run directory (docs/design.md §6): runs/<name>/ with config.json,
// metrics.csv, eval.csv and checkpoints/. CSV rows are appended and flushed
// one at a time, so a killed run leaves whole rows. Not thread-safe.
#ifndef SHRINKRL_LEARNER_RUN_DIR_H_
#define SHRINKRL_LEARNER_RUN_DIR_H_

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace shrinkrl {

// One CSV file with a fixed header, appended row by row.
class CsvWriter {
 public:
  static absl::StatusOr<std::unique_ptr<CsvWriter>> Open(
      const std::string& path, const std::vector<std::string>& columns);
  ~CsvWriter();
  // `values` are already formatted, one per column.
  absl::Status Append(const std::vector<std::string>& values);

 private:
  CsvWriter(std::FILE* file, std::string path, size_t columns)
      : file_(file), path_(std::move(path)), columns_(columns) {}
  std::FILE* file_;
  std::string path_;
  size_t columns_;
};

// Creates `dir` (and checkpoints/ and logs/). A directory holds a run once
// it has a config.json (a launcher may have made it for the logs first):
// FAILED_PRECONDITION naming it when it holds one and `resume` is false,
// NOT_FOUND when resuming one that holds none.
absl::Status PrepareRunDirectory(const std::string& dir, bool resume);
// Only the check of PrepareRunDirectory, creating nothing.
absl::Status CheckRunDirectory(const std::string& dir, bool resume);

// Checkpoint files of a run: <dir>/checkpoints/<kind>-<iteration>.ckpt,
// kind "ckpt" (the main file, which commits an iteration) or "model" (the
// model server's state of the same iteration).
std::string CheckpointPath(const std::string& dir, const std::string& kind,
                           int64_t iteration);
// The run's main checkpoint files, newest first.
std::vector<std::string> MainCheckpoints(const std::string& dir);

// Formats a double for a deterministic CSV column (%.10g; "" for unset).
std::string CsvNumber(double v);

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_RUN_DIR_H_
