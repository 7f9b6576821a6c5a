// `shrinkrl plot`: draws a run directory's curves by running
// deploy/plot_run.py under Debian's /usr/bin/python3 (matplotlib from
// python3-matplotlib). The script does the reading and drawing; this
// command finds it and passes the exit status through.
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "deploy/cli/commands.h"

namespace shrinkrl::cli {
namespace {

constexpr char kPython[] = "/usr/bin/python3";
constexpr char kScript[] = "plot_run.py";

struct PlotOptions {
  std::vector<std::string> runs;
  std::string out;
};

// Where plot_run.py may be, in order: beside an installed binary
// (<prefix>/bin/shrinkrl -> <prefix>/share/shrinkrl), the source tree this
// binary was built from (so a build-tree binary never picks up a stale
// installed copy), and the configured install prefix.
std::vector<std::string> ScriptCandidates() {
  namespace fs = std::filesystem;
  std::vector<std::string> candidates;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(
        (exe.parent_path().parent_path() / "share/shrinkrl" / kScript)
            .lexically_normal()
            .string());
  }
  candidates.push_back(absl::StrCat(SHRINKRL_PLOT_SOURCE_DIR, "/", kScript));
  candidates.push_back(absl::StrCat(SHRINKRL_PLOT_INSTALL_DIR, "/", kScript));
  return candidates;
}

int RunPlot(const PlotOptions& options) {
  auto fail = [](const std::string& message, int code) {
    std::fprintf(stderr, "shrinkrl plot: %s\n", message.c_str());
    return code;
  };
  const std::vector<std::string> candidates = ScriptCandidates();
  std::string script;
  for (const std::string& candidate : candidates) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(candidate, ec)) {
      script = candidate;
      break;
    }
  }
  if (script.empty()) {
    return fail(
        absl::StrCat(kScript, " not found; searched ",
                     absl::StrJoin(candidates, ", "), " (reinstall shrinkrl)"),
        kExitFailure);
  }
  if (access(kPython, X_OK) != 0) {
    return fail(absl::StrCat(kPython,
                             " is missing; install Debian's python3 and "
                             "python3-matplotlib (apt-get install "
                             "python3-matplotlib)"),
                kExitFailure);
  }
  std::vector<std::string> args = {kPython, script, "--prog", "shrinkrl plot"};
  args.insert(args.end(), options.runs.begin(), options.runs.end());
  if (!options.out.empty()) {
    args.push_back("--out");
    args.push_back(options.out);
  }
  std::vector<char*> argv;
  for (std::string& arg : args) argv.push_back(arg.data());
  argv.push_back(nullptr);

  std::fflush(stdout);
  std::fflush(stderr);
  const pid_t pid = fork();
  if (pid < 0) {
    return fail(
        absl::StrCat("cannot start ", kPython, ": ", std::strerror(errno)),
        kExitFailure);
  }
  if (pid == 0) {
    // Only async-signal-safe calls between fork and exec.
    execv(kPython, argv.data());
    _exit(127);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      return fail(
          absl::StrCat("waiting for ", kPython, ": ", std::strerror(errno)),
          kExitFailure);
    }
  }
  if (WIFEXITED(status)) {
    const int code = WEXITSTATUS(status);
    if (code == 127) {
      return fail(absl::StrCat("could not run ", kPython, " ", script),
                  kExitFailure);
    }
    // plot_run.py: 0 ok, 2 bad run directory, 1 anything else.
    return code == kExitUsage ? kExitUsage
                              : (code == 0 ? kExitOk : kExitFailure);
  }
  return fail(absl::StrCat(kPython, " ", script, " was killed by signal ",
                           WTERMSIG(status)),
              kExitFailure);
}

}  // namespace

void AddPlotCommand(CLI::App& app, int* exit_code) {
  auto options = std::make_shared<PlotOptions>();
  CLI::App* cmd = app.add_subcommand(
      "plot",
      "Draw learning_curve.png, shrinkage.png and model.png for one or more "
      "run directories (overlaid), into the first run directory or --out. "
      "Needs /usr/bin/python3 with python3-matplotlib");
  cmd->add_option("runs", options->runs, "Run directories")->required();
  cmd->add_option("--out", options->out,
                  "Folder for the PNGs (default: the first run directory)");
  cmd->callback([options, exit_code] { *exit_code = RunPlot(*options); });
}

}  // namespace shrinkrl::cli
