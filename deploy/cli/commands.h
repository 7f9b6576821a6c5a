// Subcommands of the `shrinkrl` front end. Each Add*Command registers one
// CLI11 subcommand on `app`; its callback does the work and sets `*exit_code`.
#ifndef SHRINKRL_DEPLOY_CLI_COMMANDS_H_
#define SHRINKRL_DEPLOY_CLI_COMMANDS_H_

#include "CLI/CLI.hpp"

namespace shrinkrl::cli {

void AddVersionCommand(CLI::App& app, int* exit_code);

}  // namespace shrinkrl::cli

#endif  // SHRINKRL_DEPLOY_CLI_COMMANDS_H_
