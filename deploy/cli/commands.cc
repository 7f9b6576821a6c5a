#include "deploy/cli/commands.h"

#include <optional>
#include <string>
#include <vector>

namespace shrinkrl::cli {

namespace {
std::vector<std::string>& StoredCommandLine() {
  static auto* args = new std::vector<std::string>;
  return *args;
}
}  // namespace

std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and friends are "errors" with code 0; keep them successful.
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }
  return std::nullopt;
}

void SetCommandLine(int argc, char** argv) {
  StoredCommandLine().assign(argv, argv + argc);
}

const std::vector<std::string>& CommandLine() { return StoredCommandLine(); }

}  // namespace shrinkrl::cli
