// `shrinkrl train` without --in-process: starts a model server (PPO-MBS), a
// learner and the actors as child processes on free loopback ports, shows
// the learner's progress (one updating line on a terminal, plain lines
// otherwise), and stops them all when the learner is done or on
// SIGINT/SIGTERM. An actor or the model server that dies is started again
// (the model server on its port and --state-dir), at most 5 times within
// 10 minutes, each restart logged; when the learner dies the run ends.
// Children get SIGTERM if the launcher dies (PR_SET_PDEATHSIG), so none is
// orphaned. Logs: <run>/logs/<process>.log.
#ifndef SHRINKRL_DEPLOY_CLI_LAUNCH_H_
#define SHRINKRL_DEPLOY_CLI_LAUNCH_H_

#include <sys/types.h>

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "learner/config.h"

namespace shrinkrl::cli {

// `train_args`: the user's training flags, passed on to shrinkrl-learner.
// `secure`: every channel with mutual TLS and a token, from a throwaway CA,
// certificate and token written to <run>/tls/ (0600) at each start.
// `metrics_port_base` > 0: --metrics-listen on 127.0.0.1, the learner on
// that port, the model server on the next, actor a on base + 2 + a.
absl::Status LaunchLocal(const TrainConfig& config,
                         const std::vector<std::string>& train_args,
                         bool secure, int metrics_port_base = 0);

// The directory of this executable, where the process binaries live.
std::string BinaryDir();

// Starts `argv` with stdin from /dev/null, stdout to `stdout_fd` and stderr
// to `log_fd`; the child gets SIGTERM when its parent dies. Reap it with
// waitpid (or wait4).
absl::StatusOr<pid_t> SpawnProcess(const std::vector<std::string>& argv,
                                   int stdout_fd, int log_fd);

}  // namespace shrinkrl::cli

#endif  // SHRINKRL_DEPLOY_CLI_LAUNCH_H_
