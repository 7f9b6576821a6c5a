#include "deploy/cli/commands.h"

#include <string>
#include <vector>

namespace shrinkrl::cli {

namespace {
std::vector<std::string>& StoredCommandLine() {
  static auto* args = new std::vector<std::string>;
  return *args;
}
}  // namespace

void SetCommandLine(int argc, char** argv) {
  StoredCommandLine().assign(argv, argv + argc);
}

const std::vector<std::string>& CommandLine() { return StoredCommandLine(); }

}  // namespace shrinkrl::cli
