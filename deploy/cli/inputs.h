// The parsers of what `shrinkrl eval` and `shrinkrl replay` read (a
// checkpoint's policy, stdin's action lines): pure functions, declared here
// so that tests and tests/fuzz reach them without running a subcommand.
#ifndef SHRINKRL_DEPLOY_CLI_INPUTS_H_
#define SHRINKRL_DEPLOY_CLI_INPUTS_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/envs/env.h"
#include "common/policy_snapshot.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl::cli {

// The policy snapshot stored in a learner checkpoint for `spec`'s sizes
// (`file` names the checkpoint in errors).
absl::StatusOr<PolicySnapshot> SnapshotFromCheckpoint(
    const proto::Checkpoint& checkpoint, const TaskSpec& spec,
    const std::string& file);

// A learner checkpoint's policy with its task: `path` is a checkpoint file
// or a run directory (its newest checkpoint); the task is the checkpoint's
// built-in one, or `task_file` when given, or the task file the run's
// config.json names. INTERNAL when a built-in task's model file is missing
// or broken (an installation problem); any other error is the input's.
struct RunPolicy {
  std::string file;  // The checkpoint file.
  proto::Checkpoint checkpoint;
  std::string env;
  std::shared_ptr<const LoadedTask> task;
  PolicySnapshot snapshot;
  // Not empty when the task's content differs from the one the run's
  // config.json records (the policy still loads: a changed camera is fine).
  std::string warning;
};
absl::StatusOr<RunPolicy> LoadRunPolicy(const std::string& path,
                                        const std::string& task_file);

// Parses one replay input line into `action` (act_dim values); on failure
// returns what is wrong, else "".
std::string ParseAction(absl::string_view line, int act_dim,
                        std::vector<double>& action);

}  // namespace shrinkrl::cli

#endif  // SHRINKRL_DEPLOY_CLI_INPUTS_H_
