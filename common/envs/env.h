// One MuJoCo environment of a task: LoadedTask holds the task and its
// compiled mjModel (shared, read-only, by every Env of the process); an Env
// owns one mjData and one Rng and is used by one thread at a time.
//
// Step order (documented and tested bit-for-bit): Reset calls mj_resetData,
// then Task::Reset (noise from the Env's Rng, mj_forward). Step clips the
// action to the action range, writes it to ctrl, calls mj_step frame_skip
// times, then computes reward and termination with Task::Reward/Terminated
// on the model states before and after. Env never resets by itself; the
// caller resets after terminated, truncated or a non-OK status. Same seed +
// same actions => bit-identical trajectory.
#ifndef SHRINKRL_COMMON_ENVS_ENV_H_
#define SHRINKRL_COMMON_ENVS_ENV_H_

#include <mujoco/mujoco.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/envs/file_task.h"
#include "common/envs/task.h"
#include "common/random.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

// A task with its compiled model. Immutable after Load; thread-safe.
class LoadedTask {
 public:
  // The built-in task `id` (common/envs/tasks.h: our id or Gym id, any case):
  // its task file and its MJCF file from the asset directory
  // (common/envs/assets.h). Errors name the id or the file and what is wrong.
  static absl::StatusOr<std::shared_ptr<const LoadedTask>> Load(
      std::string_view id);
  // The task file at `path` (docs/tasks.md), with its MJCF file relative to
  // the task file's folder. Errors name the file, the line and the field.
  static absl::StatusOr<std::shared_ptr<const LoadedTask>> LoadTaskFile(
      const std::string& path);
  // The task file `task_file` when it is not empty, else the built-in task
  // `env`: what `--task FILE` and `--env ID` select. INVALID_ARGUMENT when
  // both are empty, or both are given and `env` is not the file's id or
  // Gym id (any case).
  static absl::StatusOr<std::shared_ptr<const LoadedTask>> LoadEnvOrFile(
      const std::string& env, const std::string& task_file);
  // The built-in task `id` on another model file (tests, model variants).
  static absl::StatusOr<std::shared_ptr<const LoadedTask>> LoadWithModel(
      std::string_view id, const std::string& model_path);

  ~LoadedTask();
  LoadedTask(const LoadedTask&) = delete;
  LoadedTask& operator=(const LoadedTask&) = delete;

  const Task& task() const { return *task_; }
  const TaskSpec& spec() const { return task_->spec(); }
  const mjModel* model() const { return model_; }
  // Control step: frame_skip * timestep.
  double dt() const;
  // CRC-32C of the spec, the task file's bytes and the model file's bytes:
  // processes exchanging chunks check they simulate the same task
  // (docs/design.md §2). Paths do not enter it.
  uint32_t spec_hash() const { return spec_hash_; }

 private:
  static absl::StatusOr<std::shared_ptr<const LoadedTask>> Compile(
      const ParsedTaskFile& file, const std::string& model_path);
  LoadedTask(std::unique_ptr<const Task> task, mjModel* model,
             uint32_t spec_hash)
      : task_(std::move(task)), model_(model), spec_hash_(spec_hash) {}
  std::unique_ptr<const Task> task_;
  mjModel* model_;
  uint32_t spec_hash_;
};

struct StepResult {
  double reward = 0.0;
  bool terminated = false;  // done(s') fired: no bootstrap.
  bool truncated = false;   // Episode limit reached: bootstrap from V(s').
                            // Never true together with terminated.
  // Non-OK when MuJoCo raised a warning that makes the step meaningless
  // (instability, NaN/Inf state): the step's outputs are not to be used and
  // the caller must Reset. The process never aborts for it.
  absl::Status status;
};

class Env {
 public:
  Env(std::shared_ptr<const LoadedTask> task, uint64_t seed,
      double reset_noise_scale);
  ~Env();
  Env(const Env&) = delete;
  Env& operator=(const Env&) = delete;

  // Starts an episode; writes the initial model state (observation prefix).
  void Reset(std::span<double> state);
  // Advances one control step with `action` (clipped to the action range);
  // writes the next model state. A non-finite action, a MuJoCo error or
  // warning, or a call before Reset gives a non-OK status (and the Env
  // refuses to step until the next Reset).
  StepResult Step(std::span<const double> action, std::span<double> next_state);

  // The simulator and episode state (qpos, qvel, act, warm start, time,
  // ctrl, RNG, step counter), for checkpoints: an Env restored from it
  // continues bit for bit. Restore rejects state of another model's shape
  // (INVALID_ARGUMENT naming the field) and then changes nothing.
  proto::EnvState SaveState() const;
  absl::Status RestoreState(const proto::EnvState& state);
  // The same state in the bytes that checkpoints of commit ccfa45b and
  // before hold.
  absl::Status RestoreLegacyState(const std::string& bytes);

  const LoadedTask& loaded_task() const { return *task_; }
  const TaskSpec& spec() const { return task_->spec(); }
  int elapsed_steps() const { return elapsed_steps_; }
  const mjData* data() const { return data_; }

 private:
  std::shared_ptr<const LoadedTask> task_;
  mjData* data_;
  Rng rng_;
  double reset_noise_scale_;
  int elapsed_steps_ = 0;
  bool needs_reset_ = true;
  std::vector<double> state_before_;
  std::vector<double> clipped_action_;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_ENVS_ENV_H_
