// The training flags of docs/design.md §8, shared by `shrinkrl train` and the
// `shrinkrl-learner` process (the launcher passes its flags through), and
// their resolution into a TrainConfig: preset values apply unless the flag
// is given.
#ifndef SHRINKRL_DEPLOY_CLI_TRAIN_FLAGS_H_
#define SHRINKRL_DEPLOY_CLI_TRAIN_FLAGS_H_

#include <map>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "learner/config.h"

namespace shrinkrl::cli {

struct TrainFlags {
  TrainConfig config;
  std::string truncation;  // Empty: the preset's.
  double fixed_alpha = -1.0;
  bool resume_if_exists = false;
  // The learner's, not in config.json: it changes what a batch holds only
  // when an actor falls silent.
  double grant_timeout_s = 60.0;
  CLI::Option* env_option = nullptr;  // Whether --env was given.
  // Options the preset governs, so an explicit flag wins over the preset.
  std::map<std::string, CLI::Option*> preset_options;
};

// Registers the flags on `cmd`; `flags` must outlive the parse.
void AddTrainFlags(CLI::App* cmd, TrainFlags* flags);

// Every flag of `shrinkrl train`: the training flags and the launcher's own
// (how the run is carried out). `shrinkrl sweep` checks its plan lines
// against the same set.
struct TrainCommandFlags {
  TrainFlags train;
  bool in_process = false;
  bool secure = false;
  int metrics_port_base = 0;
};
void AddTrainCommandFlags(CLI::App* cmd, TrainCommandFlags* flags);

// The validated config; errors are user errors naming the flag.
absl::StatusOr<TrainConfig> ResolveTrainFlags(TrainFlags& flags);

// --resume-if-exists on a resolved config: sets `resume` when the run
// directory has a checkpoint, moves a run without one aside (saying so on
// stderr), and refuses a finished run (FAILED_PRECONDITION). `who` opens
// its messages.
absl::Status ResolveResumeIfExists(TrainConfig* config, const std::string& who);

// Exit code for a failed run: kExitUsage when the input was wrong.
int ExitCodeFor(const absl::Status& status);

}  // namespace shrinkrl::cli

#endif  // SHRINKRL_DEPLOY_CLI_TRAIN_FLAGS_H_
