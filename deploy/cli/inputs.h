// The parsers of what `shrinkrl eval` and `shrinkrl replay` read (a
// checkpoint's policy, stdin's action lines): pure functions, declared here
// so that tests and tests/fuzz reach them without running a subcommand.
#ifndef SHRINKRL_DEPLOY_CLI_INPUTS_H_
#define SHRINKRL_DEPLOY_CLI_INPUTS_H_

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

// Parses one replay input line into `action` (act_dim values); on failure
// returns what is wrong, else "".
std::string ParseAction(absl::string_view line, int act_dim,
                        std::vector<double>& action);

}  // namespace shrinkrl::cli

#endif  // SHRINKRL_DEPLOY_CLI_INPUTS_H_
