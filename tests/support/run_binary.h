// Runs the real built `shrinkrl` binary as a subprocess for end-to-end
// tests, capturing exit code, stdout and stderr.
#ifndef SHRINKRL_TESTS_SUPPORT_RUN_BINARY_H_
#define SHRINKRL_TESTS_SUPPORT_RUN_BINARY_H_

#include <map>
#include <string>
#include <vector>

namespace shrinkrl::testing {

struct RunResult {
  int exit_code = -1;  // -1 when killed by a signal.
  std::string out;
  std::string err;
};

// `shrinkrl <args>` (args are passed through the shell) with `input` on
// stdin, run in `workdir` (a fresh temporary directory when empty).
RunResult RunShrinkrl(const std::string& args, const std::string& input = "",
                      const std::string& workdir = "");

// Starts `shrinkrl <args>` in `workdir` without waiting (output to
// workdir/<log_name>); returns its pid, or -1. Reap it with WaitFor. With
// `own_group` it leads a process group of its own (its pid), which
// kill(-pid, ...) reaches with every process it starts.
int StartShrinkrl(const std::string& args, const std::string& workdir,
                  const std::string& log_name, bool own_group = false);
// Same for another built program (e.g. "shrinkrl-actor").
int StartProgram(const std::string& program, const std::string& args,
                 const std::string& workdir, const std::string& log_name,
                 bool own_group = false);
// Waits for `pid`; its exit code, or -1 when a signal ended it.
int WaitFor(int pid);

// A CSV text without its wall-clock columns (header names ending in _s or
// _per_s): what two runs with the same seed must agree on.
std::string WithoutWallClock(const std::string& csv);

// The whole file, or "" when it cannot be read.
std::string ReadTextFile(const std::string& path);

// The rows of a CSV file with a header line, each as column -> field.
using CsvRows = std::vector<std::map<std::string, std::string>>;
CsvRows ReadCsv(const std::string& path);

}  // namespace shrinkrl::testing

#endif  // SHRINKRL_TESTS_SUPPORT_RUN_BINARY_H_
