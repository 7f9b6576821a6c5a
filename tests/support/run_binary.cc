#include "tests/support/run_binary.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "tests/support/test_paths.h"

namespace shrinkrl::testing {

std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

RunResult RunShrinkrl(const std::string& args, const std::string& input,
                      const std::string& workdir) {
  const std::string io = MakeTempDir("run_shrinkrl");
  const std::string dir = workdir.empty() ? io : workdir;
  std::ofstream(io + "/in") << input;
  const std::string command =
      absl::StrCat("cd '", dir, "' && '", BinaryDir(), "/deploy/shrinkrl' ",
                   args, " < '", io, "/in' > '", io, "/out' 2> '", io, "/err'");
  const int status = std::system(command.c_str());
  RunResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.out = ReadTextFile(io + "/out");
  result.err = ReadTextFile(io + "/err");
  return result;
}

CsvRows ReadCsv(const std::string& path) {
  const std::vector<std::string> lines =
      absl::StrSplit(ReadTextFile(path), '\n', absl::SkipEmpty());
  CsvRows rows;
  if (lines.empty()) return rows;
  const std::vector<std::string> header = absl::StrSplit(lines[0], ',');
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::vector<std::string> fields = absl::StrSplit(lines[i], ',');
    std::map<std::string, std::string> row;
    for (size_t k = 0; k < header.size() && k < fields.size(); ++k) {
      row[header[k]] = fields[k];
    }
    rows.push_back(row);
  }
  return rows;
}

std::string WithoutWallClock(const std::string& csv) {
  const std::vector<std::string> lines =
      absl::StrSplit(csv, '\n', absl::SkipEmpty());
  if (lines.empty()) return "";
  const std::vector<std::string> header = absl::StrSplit(lines[0], ',');
  std::string out;
  for (const std::string& line : lines) {
    const std::vector<std::string> fields = absl::StrSplit(line, ',');
    for (size_t i = 0; i < fields.size() && i < header.size(); ++i) {
      if (!header[i].ends_with("_s") && !header[i].ends_with("_per_s")) {
        absl::StrAppend(&out, fields[i], ",");
      }
    }
    out += "\n";
  }
  return out;
}

int StartShrinkrl(const std::string& args, const std::string& workdir,
                  const std::string& log_name, bool own_group) {
  return StartProgram("shrinkrl", args, workdir, log_name, own_group);
}

int StartProgram(const std::string& program, const std::string& args,
                 const std::string& workdir, const std::string& log_name,
                 bool own_group) {
  const std::string command =
      absl::StrCat("cd '", workdir, "' && exec '", BinaryDir(), "/deploy/",
                   program, "' ", args, " > '", log_name, "' 2>&1");
  const pid_t pid = fork();
  if (pid == 0) {
    if (own_group) setpgid(0, 0);
    execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  if (pid > 0 && own_group) setpgid(pid, pid);  // Either side may run first.
  return pid;
}

int WaitFor(int pid) {
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace shrinkrl::testing
