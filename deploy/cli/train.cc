// `shrinkrl train`: the training flags (train_flags.h) onto a TrainConfig,
// then either the in-process runner or the local launcher of the three
// processes (launch.h).
#include <sys/resource.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "common/file_util.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/launch.h"
#include "deploy/cli/train_flags.h"
#include "learner/in_process.h"
#include "learner/training_loop.h"

namespace shrinkrl::cli {
namespace {

// The one line a finished run ends with: its last evaluation, wall time,
// directory and how to plot it.
void PrintSummary(const TrainConfig& config, absl::Duration wall) {
  const std::string dir = RunDirectory(config);
  std::string eval = "no evaluation";
  if (absl::StatusOr<std::string> text = ReadFile(dir + "/eval.csv");
      text.ok()) {
    const std::vector<std::string> rows =
        absl::StrSplit(*text, '\n', absl::SkipEmpty());
    std::vector<std::string> last;
    if (rows.size() > 1) last = absl::StrSplit(rows.back(), ',');
    double value = 0.0;
    if (last.size() > 3 && absl::SimpleAtod(last[3], &value)) {
      eval = absl::StrFormat("final eval return %.4g (at %s steps)", value,
                             last[1]);
    }
  }
  std::printf(
      "done: %s; wall %s; run directory %s; plots: shrinkrl plot %s (writes "
      "%s/learning_curve.png)\n",
      eval.c_str(),
      absl::FormatDuration(absl::Trunc(wall, absl::Seconds(1))).c_str(),
      dir.c_str(), dir.c_str(), dir.c_str());
}

}  // namespace

void AddTrainCommand(CLI::App& app, int* exit_code,
                     EvalRecorderFactory make_recorder) {
  auto flags = std::make_shared<TrainCommandFlags>();
  CLI::App* cmd = app.add_subcommand(
      "train",
      "Train a policy with PPO, PPO-STS or PPO-MBS: starts a model server, a "
      "learner and --actors actors on loopback (or one process with "
      "--in-process)");
  AddTrainCommandFlags(cmd, flags.get());
  cmd->callback([flags, exit_code, make_recorder] {
    auto fail = [&](const absl::Status& s) {
      std::fprintf(stderr, "shrinkrl train: %s\n",
                   std::string(s.message()).c_str());
      *exit_code = ExitCodeFor(s);
    };
    absl::StatusOr<TrainConfig> config = ResolveTrainFlags(flags->train);
    if (!config.ok()) return fail(config.status());
    const absl::Time start = absl::Now();
    if (flags->in_process) {
      if (absl::Status s = RunInProcess(*config, stdout, make_recorder);
          !s.ok()) {
        return fail(s);
      }
      rusage usage = {};
      getrusage(RUSAGE_SELF, &usage);
      std::printf("shrinkrl train: peak RSS: in-process %ld MiB\n",
                  (usage.ru_maxrss + 512) / 1024);
      PrintSummary(*config, absl::Now() - start);
      *exit_code = kExitOk;
      return;
    }
    // The learner gets the user's own flags (everything after "train"),
    // less the launcher's own.
    std::vector<std::string> args;
    bool after = false;
    bool skip_value = false;
    for (const std::string& a : CommandLine()) {
      const bool own = a == "--secure" || a == "--metrics-port-base" ||
                       a.starts_with("--metrics-port-base=");
      if (after && !own && !skip_value) args.push_back(a);
      skip_value = a == "--metrics-port-base";
      after = after || a == "train";
    }
    absl::Status s =
        LaunchLocal(*config, args, flags->secure, flags->metrics_port_base);
    if (absl::IsCancelled(s)) {
      std::fprintf(stderr, "shrinkrl train: %s\n",
                   std::string(s.message()).c_str());
      *exit_code = 130;
      return;
    }
    if (!s.ok()) return fail(s);
    PrintSummary(*config, absl::Now() - start);
    *exit_code = kExitOk;
  });
}

}  // namespace shrinkrl::cli
