// `shrinkrl`: the front end. Parses the command line and hands each
// subcommand to its library; a user error is one line on stderr and exit 2.
#include <cstdio>

#include "CLI/CLI.hpp"
#include "deploy/cli/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"shrinkrl: PPO, PPO-STS and PPO-MBS on MuJoCo"};
  app.require_subcommand(1);
  int exit_code = 0;
  shrinkrl::cli::AddVersionCommand(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return exit_code;
}
