#include "tests/support/run_binary.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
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

int StartShrinkrl(const std::string& args, const std::string& workdir,
                  const std::string& log_name) {
  const std::string command =
      absl::StrCat("cd '", workdir, "' && exec '", BinaryDir(),
                   "/deploy/shrinkrl' ", args, " > '", log_name, "' 2>&1");
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

int WaitFor(int pid) {
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace shrinkrl::testing
