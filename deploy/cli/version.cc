#include <cstdio>

#include "deploy/cli/commands.h"

namespace shrinkrl::cli {

void AddVersionCommand(CLI::App& app, int* exit_code) {
  CLI::App* cmd = app.add_subcommand("version", "Print the shrinkrl version");
  cmd->callback([exit_code] {
    std::printf("shrinkrl %s\n", SHRINKRL_VERSION);
    *exit_code = 0;
  });
}

}  // namespace shrinkrl::cli
