// A task declared by a task file (proto/task.proto, docs/tasks.md) and
// bound to its compiled model: every built-in task and every user's task is
// one of these. Immutable after Create; thread-safe.
#ifndef SHRINKRL_COMMON_ENVS_FILE_TASK_H_
#define SHRINKRL_COMMON_ENVS_FILE_TASK_H_

#include <mujoco/mujoco.h>

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/envs/task.h"
#include "google/protobuf/text_format.h"
#include "proto/task.pb.h"

namespace shrinkrl {

// A task file's text, parsed. Errors (INVALID_ARGUMENT) read
// "FILE:LINE:COLUMN: what is wrong", for syntax errors and unknown fields
// alike.
struct ParsedTaskFile {
  proto::Task task;
  std::string file_name;  // As given, for messages.
  std::string text;       // The file's bytes (they go into the spec hash).
  // Where each field was written, for the checks against the model.
  std::shared_ptr<const google::protobuf::TextFormat::ParseInfoTree> locations;
};
absl::StatusOr<ParsedTaskFile> ParseTaskFile(const std::string& text,
                                             const std::string& file_name);

class FileTask final : public Task {
 public:
  // Checks the file against `model` (names it uses, index ranges, the
  // action range, sizes, signs) and resolves its names. `model_file` is the
  // MJCF path, for the spec. Errors (INVALID_ARGUMENT) name the file, the
  // line and the field.
  static absl::StatusOr<std::unique_ptr<FileTask>> Create(
      const ParsedTaskFile& file, const mjModel* model,
      const std::string& model_file);

  const TaskSpec& spec() const override { return spec_; }
  void Reset(const mjModel* model, mjData* data, double noise_scale,
             Rng& rng) const override;
  void EncodeModelState(const mjModel* model, const mjData* data,
                        std::span<double> state) const override;
  double Reward(std::span<const double> s, std::span<const double> a,
                std::span<const double> s_next, double dt) const override;
  bool Terminated(std::span<const double> s_next) const override;

  // A source, resolved against the model: what it reads and where its
  // entries go in the model state. Public for the .cc's helpers only.
  struct Source {
    proto::Source::KindCase kind;
    int first = 0;  // Index into the model state.
    int size = 0;
    int start = 0;  // Into the simulator array (bodies for c* arrays).
    double clip = 0.0;
    std::vector<int> axes;  // Position sources.
    int object = -1;        // Body or site id.
    int minus_object = -1;  // body_xpos_difference.
  };

 private:
  class Builder;  // Create's steps (file_task.cc).
  FileTask() = default;

  TaskSpec spec_;
  proto::Task file_;
  std::vector<Source> sources_;
  // Model-state indices each reward term and healthy range reads, resolved
  // from source names.
  struct Term {
    proto::RewardTerm::KindCase kind;
    double weight = 1.0;
    std::vector<int> entries;  // Into s or s'.
    std::vector<int> minus;    // distance: the subtracted source's entries.
    std::vector<double> scales;
    std::vector<double> offsets;
    double scale = 1.0;
    bool has_max = false;
    double max = 0.0;
    bool before_step = false;
  };
  std::vector<Term> terms_;
  struct Healthy {
    std::vector<int> entries;
    bool has_min = false;
    double min = 0.0;
    bool has_max = false;
    double max = 0.0;
    bool inclusive = false;
  };
  std::vector<Healthy> healthy_;
  bool finite_state_ = false;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_ENVS_FILE_TASK_H_
