// `shrinkrl replay`: a deterministic stepping tool. Reads one action per
// stdin line, steps the task, prints `step,reward,terminated,obs...` per
// step with %.17g (the format of tests/data/*.csv).
#include <charconv>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "absl/strings/strip.h"
#include "common/envs/env.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/inputs.h"
#include "deploy/cli/process_flags.h"

namespace shrinkrl::cli {

std::string ParseAction(absl::string_view line, int act_dim,
                        std::vector<double>& action) {
  const std::vector<absl::string_view> fields = absl::StrSplit(line, ',');
  const std::string expected =
      absl::StrCat("expected ", act_dim, " comma-separated numbers");
  if (static_cast<int>(fields.size()) != act_dim) {
    return absl::StrCat(expected, ", got ", fields.size(), " field",
                        fields.size() == 1 ? "" : "s");
  }
  for (int j = 0; j < act_dim; ++j) {
    const absl::string_view field = absl::StripAsciiWhitespace(fields[j]);
    double value = 0.0;
    const char* end = field.data() + field.size();
    const auto [ptr, ec] = std::from_chars(field.data(), end, value);
    if (field.empty() || ec != std::errc() || ptr != end ||
        !std::isfinite(value)) {
      return absl::StrCat(expected, "; field ", j + 1, " ('", field,
                          "') is not a finite number");
    }
    action[j] = value;
  }
  return "";
}

namespace {

struct ReplayOptions {
  std::string env;
  std::string task_file;
  double reset_noise = 0.0;
  uint64_t seed = 0;
};

int RunReplay(const ReplayOptions& options) {
  auto loaded = LoadedTask::LoadEnvOrFile(options.env, options.task_file);
  if (!loaded.ok()) {
    std::fprintf(stderr, "shrinkrl replay: %s\n",
                 std::string(loaded.status().message()).c_str());
    // An unknown id or a bad task file is the user's; a missing model file
    // of a built-in task is the installation's.
    return absl::IsInvalidArgument(loaded.status()) ? kExitUsage : kExitFailure;
  }
  Env env(*loaded, options.seed, options.reset_noise);
  const TaskSpec& spec = env.spec();
  std::vector<double> state(spec.model_state_dim());
  std::vector<double> action(spec.act_dim);
  env.Reset(state);

  std::string line;
  int line_number = 0;
  for (int step = 0; step < spec.max_episode_steps; ++step) {
    if (!std::getline(std::cin, line)) break;
    ++line_number;
    const absl::string_view text =
        absl::StripTrailingAsciiWhitespace(line);  // Tolerates CRLF.
    const std::string error = ParseAction(text, spec.act_dim, action);
    if (!error.empty()) {
      std::fflush(stdout);
      std::fprintf(stderr, "shrinkrl replay: stdin line %d: %s for task %s\n",
                   line_number, error.c_str(), spec.id.c_str());
      return kExitUsage;
    }
    const StepResult result = env.Step(action, state);
    if (!result.status.ok()) {
      std::fflush(stdout);
      std::fprintf(stderr, "shrinkrl replay: stdin line %d: %s\n", line_number,
                   std::string(result.status.message()).c_str());
      return kExitFailure;
    }
    std::printf("%d,%.17g,%d", step, result.reward, result.terminated ? 1 : 0);
    for (int i = 0; i < spec.obs_dim; ++i) std::printf(",%.17g", state[i]);
    std::printf("\n");
    if (result.terminated) break;
  }
  std::fflush(stdout);
  return kExitOk;
}

}  // namespace

void AddReplayCommand(CLI::App& app, int* exit_code) {
  auto options = std::make_shared<ReplayOptions>();
  CLI::App* cmd = app.add_subcommand(
      "replay",
      "Step a task with actions from stdin (one comma-separated action per "
      "line, clipped to the action range) and print "
      "`step,reward,terminated,obs_0,...` per step (%.17g, no header). Stops "
      "after the terminating step or at the episode limit.");
  AddTaskFlags(cmd, &options->env, &options->task_file);
  cmd->add_option("--reset-noise", options->reset_noise,
                  "Scale of the reset noise (1 = the Gym default "
                  "distribution); default 0: the model's qpos0 and zero "
                  "velocity, for deterministic comparisons")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            double value = 0.0;
            if (!CLI::detail::lexical_cast(text, value) ||
                !std::isfinite(value) || value < 0.0) {
              return "expected a finite number >= 0, got '" + text + "'";
            }
            return "";
          },
          "X>=0"))
      ->capture_default_str();
  cmd->add_option("--seed", options->seed,
                  "Seed of the reset noise (no effect with --reset-noise 0)")
      ->capture_default_str();
  cmd->callback([options, exit_code] { *exit_code = RunReplay(*options); });
}

}  // namespace shrinkrl::cli
