// `shrinkrl`: the front end. Parses the command line and hands each
// subcommand to its library; a user error is one message on stderr and
// exit 2 (CLI11's own parse-error codes are folded into 2).
#include <cstdio>
#include <optional>

#include "CLI/CLI.hpp"
#include "deploy/cli/commands.h"
#include "deploy/render/eval_video.h"

int main(int argc, char** argv) {
  CLI::App app{"shrinkrl: PPO, PPO-STS and PPO-MBS on MuJoCo"};
  app.require_subcommand(1);
  int exit_code = shrinkrl::cli::kExitOk;
  shrinkrl::cli::AddVersionCommand(app, &exit_code);
  shrinkrl::cli::AddEnvsCommand(app, &exit_code);
  shrinkrl::cli::AddReplayCommand(app, &exit_code);
  shrinkrl::cli::AddTrainCommand(app, &exit_code,
                                 shrinkrl::MakeEvalVideoRecorder);
  shrinkrl::cli::AddSweepCommand(app, &exit_code);
  shrinkrl::cli::AddEvalCommand(app, &exit_code);
  shrinkrl::cli::AddRenderCommand(app, &exit_code);
  shrinkrl::cli::AddPlotCommand(app, &exit_code);
  shrinkrl::cli::AddGradientStudyCommand(app, &exit_code);
  shrinkrl::cli::AddHealthCommand(app, &exit_code);
  shrinkrl::cli::AddCredentialsCommand(app, &exit_code);
  shrinkrl::cli::SetCommandLine(argc, argv);
  if (const std::optional<int> code =
          shrinkrl::cli::ParseCommandLine(app, argc, argv)) {
    return *code;
  }
  return exit_code;
}
