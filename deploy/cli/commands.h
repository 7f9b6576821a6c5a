// Subcommands of the `shrinkrl` front end. Each Add*Command registers one
// CLI11 subcommand on `app`; its callback does the work and sets `*exit_code`
// (0 success, 1 run-time failure, 2 user error such as malformed input).
#ifndef SHRINKRL_DEPLOY_CLI_COMMANDS_H_
#define SHRINKRL_DEPLOY_CLI_COMMANDS_H_

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "common/metrics.h"
#include "common/metrics_http.h"
#include "common/rpc/security.h"
#include "learner/evaluator.h"

namespace shrinkrl::cli {

// Exit codes shared by the subcommands.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

void AddVersionCommand(CLI::App& app, int* exit_code);
// `shrinkrl envs`: one aligned line per registered task.
void AddEnvsCommand(CLI::App& app, int* exit_code);
// `shrinkrl replay --env ID [--reset-noise X] [--seed N]`: steps a task
// with the actions read from stdin and prints one CSV line per step.
void AddReplayCommand(CLI::App& app, int* exit_code);
// `shrinkrl train ...`: see deploy/cli/train.cc and docs/design.md §8.
// `make_recorder` serves --video-every in-process (null: no videos).
void AddTrainCommand(CLI::App& app, int* exit_code,
                     EvalRecorderFactory make_recorder = nullptr);
// `shrinkrl sweep --plan FILE ...`: see deploy/cli/sweep.cc.
void AddSweepCommand(CLI::App& app, int* exit_code);
// `shrinkrl eval RUN_OR_CHECKPOINT ...`: see deploy/cli/eval.cc.
void AddEvalCommand(CLI::App& app, int* exit_code);
// `shrinkrl render --run DIR|--task FILE|--env ID --out OUT ...`: see
// deploy/cli/render.cc.
void AddRenderCommand(CLI::App& app, int* exit_code);
// `shrinkrl plot RUN_DIR...`: see deploy/cli/plot.cc.
void AddPlotCommand(CLI::App& app, int* exit_code);
// `shrinkrl gradient-study --run DIR ...`: see deploy/cli/gradient_study.cc.
void AddGradientStudyCommand(CLI::App& app, int* exit_code);
// `shrinkrl health HOST:PORT`: the gRPC health check of a server.
void AddHealthCommand(CLI::App& app, int* exit_code);
// `shrinkrl credentials DIR`: see deploy/cli/credentials.cc.
void AddCredentialsCommand(CLI::App& app, int* exit_code);

// Parses the command line. Returns the exit code when parsing ends the
// program (--help and friends: 0; a bad flag: kExitUsage, after CLI11's
// message), or nullopt to go on.
std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv);

// Registers the TLS and token flags of a process that serves (`server`),
// connects to servers (`client`) or both; `files` must outlive the parse.
void AddSecurityFlags(CLI::App* app, rpc::SecurityFiles* files, bool server,
                      bool client);

// --metrics-listen HOST:PORT (empty: off); `listen` must outlive the parse.
void AddMetricsFlag(CLI::App* app, std::string* listen);
// Serves `registry` (with shrinkrl_build_info{role=...} added) on `listen`
// and logs the URL; null when `listen` is empty. Errors name the flag. The
// registry must outlive the server.
absl::StatusOr<std::unique_ptr<metrics::HttpServer>> StartMetrics(
    const std::string& listen, const std::string& role,
    metrics::Registry* registry);

// The process's command line, kept by main for subcommands that pass flags
// on to child processes.
void SetCommandLine(int argc, char** argv);
const std::vector<std::string>& CommandLine();

}  // namespace shrinkrl::cli

#endif  // SHRINKRL_DEPLOY_CLI_COMMANDS_H_
