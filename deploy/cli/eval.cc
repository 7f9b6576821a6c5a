// `shrinkrl eval`: loads the policy of a learner checkpoint (a run
// directory's newest checkpoint or an explicit file) and runs the
// deterministic mean policy for whole episodes on the task the checkpoint
// was trained on. Prints a summary line, then one line per episode.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "actor/evaluate.h"
#include "common/checkpoint.h"
#include "common/envs/env.h"
#include "common/envs/tasks.h"
#include "common/file_util.h"
#include "common/gaussian_policy.h"
#include "common/policy_snapshot.h"
#include "common/state_codec.h"
#include "common/status_macros.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/inputs.h"
#include "learner/config.h"
#include "learner/learner.h"
#include "learner/run_dir.h"

namespace shrinkrl::cli {

absl::StatusOr<PolicySnapshot> SnapshotFromCheckpoint(
    const proto::Checkpoint& checkpoint, const TaskSpec& spec,
    const std::string& file) {
  const GaussianPolicy<float> shape(spec.obs_dim, spec.act_dim);
  PolicySnapshot snapshot;
  snapshot.obs_dim = spec.obs_dim;
  snapshot.act_dim = spec.act_dim;
  absl::StatusOr<proto::LearnerState> state = LearnerStateOf(checkpoint);
  if (!state.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint '", file, "': ", state.status().message()));
  }
  snapshot.version = state->version();
  absl::StatusOr<std::span<const double>> params =
      internal::GetTensor(checkpoint, "policy", shape.num_params());
  if (!params.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint '", file, "': ", params.status().message(),
                     " (task '", spec.id, "')"));
  }
  snapshot.params.assign(params->begin(), params->end());
  auto obs = checkpoint.normalizers().find("obs");
  if (obs == checkpoint.normalizers().end()) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint '", file, "' has no 'obs' normalizer"));
  }
  snapshot.obs_normalizer = obs->second;
  GaussianPolicy<float> policy = shape;
  RunningNormalizer normalizer(spec.obs_dim);
  if (absl::Status s = LoadSnapshot(snapshot, &policy, &normalizer); !s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint '", file, "': ", s.message()));
  }
  return snapshot;
}

namespace {

struct EvalOptions {
  std::string path;
  int episodes = 10;
  uint64_t seed = 0;
  int steps_limit = 0;
  std::string task_file;  // Empty: the run's (config.json) for a task file.
};

// The config.json of the run whose checkpoints/ folder holds `checkpoint`,
// when there is a readable one.
std::optional<TrainConfig> RecordedConfig(const std::string& checkpoint) {
  const std::filesystem::path run =
      std::filesystem::path(checkpoint).parent_path().parent_path();
  const absl::StatusOr<std::string> json = ReadFile(run / "config.json");
  if (!json.ok()) return std::nullopt;
  absl::StatusOr<TrainConfig> config =
      ConfigFromJson(*json, (run / "config.json").string());
  if (!config.ok()) return std::nullopt;
  return *std::move(config);
}

// The checkpoint file `path` names: itself, or a run directory's newest.
absl::StatusOr<std::string> ResolveCheckpoint(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) {
    return absl::NotFoundError(
        absl::StrCat("no such file or directory '", path,
                     "' (expected a run directory or a checkpoint file)"));
  }
  if (!fs::is_directory(status)) return path;
  const std::vector<std::string> checkpoints = MainCheckpoints(path);
  if (checkpoints.empty()) {
    return absl::NotFoundError(absl::StrCat(
        "'", path,
        "' is a directory without checkpoints (looked for "
        "checkpoints/ckpt-*.ckpt; expected a run directory written by "
        "`shrinkrl train`, or a checkpoint file)"));
  }
  return checkpoints.front();
}

}  // namespace

absl::StatusOr<RunPolicy> LoadRunPolicy(const std::string& path,
                                        const std::string& task_file_flag) {
  RunPolicy out;
  ASSIGN_OR_RETURN(out.file, ResolveCheckpoint(path));
  // Read and decode errors (missing, truncated, foreign) name the file.
  absl::StatusOr<proto::Checkpoint> checkpoint = ReadCheckpoint(out.file);
  if (!checkpoint.ok()) {
    return absl::InvalidArgumentError(checkpoint.status().message());
  }
  out.checkpoint = *std::move(checkpoint);
  const std::string& file = out.file;
  if (out.checkpoint.kind() != "learner") {
    return absl::InvalidArgumentError(absl::StrCat(
        "checkpoint '", file, "' is of kind '", out.checkpoint.kind(),
        "', expected a learner checkpoint"));
  }
  const absl::StatusOr<proto::LearnerState> state =
      LearnerStateOf(out.checkpoint);
  if (!state.ok() || state->env().empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "checkpoint '", file, "' names no task: ", state.status().message()));
  }
  out.env = state->env();
  const std::optional<TrainConfig> recorded = RecordedConfig(file);
  std::string task_file = task_file_flag;
  if (task_file.empty() && !FindBuiltinTask(out.env).ok()) {
    task_file = recorded.has_value() ? recorded->task_file() : "";
    if (task_file.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("checkpoint '", file, "' is of task '", out.env,
                       "', which is not built in, and its run's "
                       "config.json names no task file: give --task"));
    }
  }
  absl::StatusOr<std::shared_ptr<const LoadedTask>> task =
      LoadedTask::LoadEnvOrFile(out.env, task_file);
  if (!task.ok()) {
    // A bad task file is the user's input; a missing or broken model file
    // of a built-in task is an installation problem.
    return task_file.empty() ? absl::InternalError(task.status().message())
                             : task.status();
  }
  out.task = *std::move(task);
  if (out.task->spec().id != out.env) {
    return absl::InvalidArgumentError(absl::StrCat(
        "checkpoint '", file, "' is of task '", out.env, "', the task file '",
        task_file, "' is of task '", out.task->spec().id, "'"));
  }
  if (recorded.has_value() && recorded->has_task_hash() &&
      recorded->task_hash() != out.task->spec_hash()) {
    out.warning = absl::StrFormat(
        "the task's content hash is %08x, the run's config.json has %08x: "
        "its task file or MJCF file changed since the run trained",
        out.task->spec_hash(), recorded->task_hash());
  }
  ASSIGN_OR_RETURN(out.snapshot, SnapshotFromCheckpoint(
                                     out.checkpoint, out.task->spec(), file));
  return out;
}

namespace {

// Everything between the command line and the printed result.
int RunEval(const EvalOptions& options) {
  auto fail = [](const std::string& message, int code) {
    std::fprintf(stderr, "shrinkrl eval: %s\n", message.c_str());
    return code;
  };
  absl::StatusOr<RunPolicy> run =
      LoadRunPolicy(options.path, options.task_file);
  if (!run.ok()) {
    return fail(std::string(run.status().message()),
                absl::IsInternal(run.status()) ? kExitFailure : kExitUsage);
  }
  if (!run->warning.empty()) {
    std::fprintf(stderr, "shrinkrl eval: warning: %s\n", run->warning.c_str());
  }
  absl::StatusOr<EvalResult> result =
      EvaluateEpisodes(run->task, run->snapshot, options.episodes, options.seed,
                       options.steps_limit);
  if (!result.ok()) {
    return fail(std::string(result.status().message()), kExitFailure);
  }
  std::printf(
      "checkpoint %s env %s version %lld iteration %lld env_steps %lld\n",
      run->file.c_str(), run->env.c_str(),
      static_cast<long long>(run->snapshot.version),
      static_cast<long long>(run->checkpoint.iteration()),
      static_cast<long long>(run->checkpoint.env_steps()));
  std::printf("episodes %d return_mean %.6f return_std %.6f steps %lld\n",
              result->episodes, result->return_mean, result->return_std,
              static_cast<long long>(result->steps));
  for (int i = 0; i < result->episodes; ++i) {
    std::printf("episode %d return %.6f length %d\n", i, result->returns[i],
                result->lengths[i]);
  }
  std::fflush(stdout);
  return kExitOk;
}

}  // namespace

void AddEvalCommand(CLI::App& app, int* exit_code) {
  auto options = std::make_shared<EvalOptions>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Run the deterministic (mean) policy of a checkpoint for whole "
      "episodes on the task it was trained on, and print `episodes N "
      "return_mean X return_std Y steps S` then `episode i return R length "
      "L` per episode");
  cmd->add_option("run_or_checkpoint", options->path,
                  "A run directory (uses its newest checkpoint) or a "
                  "checkpoint file")
      ->required();
  cmd->add_option("--task", options->task_file,
                  "The run's task file (default: the one its config.json "
                  "names, for a run on a task file)");
  cmd->add_option("--episodes", options->episodes, "Episodes to run")
      ->check(CLI::Range(1, 1'000'000))
      ->capture_default_str();
  cmd->add_option("--seed", options->seed,
                  "Seed of the reset noise (same seed, same episodes)")
      ->capture_default_str();
  cmd->add_option("--steps-limit", options->steps_limit,
                  "Cut each episode after this many steps (0 = the task's "
                  "own episode limit; it can only shorten episodes)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->callback([options, exit_code] { *exit_code = RunEval(*options); });
}

}  // namespace shrinkrl::cli
