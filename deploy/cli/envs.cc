// `shrinkrl envs`: the built-in tasks (or the task files given) and their
// specs, one aligned line each after a header.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "common/envs/env.h"
#include "common/envs/task.h"
#include "common/envs/tasks.h"
#include "deploy/cli/commands.h"

namespace shrinkrl::cli {

void AddEnvsCommand(CLI::App& app, int* exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "envs",
      "List the built-in tasks (--env ids), or the task files given with "
      "--task, with observation and action dimensions, model-state "
      "dimension, frame skip and episode limit");
  auto files = std::make_shared<std::vector<std::string>>();
  cmd->add_option("--task", *files,
                  "Task files to list instead of the built-in tasks "
                  "(checked as `shrinkrl train` checks them)");
  cmd->callback([exit_code, files] {
    std::vector<std::shared_ptr<const LoadedTask>> tasks;
    const auto add = [&](absl::StatusOr<std::shared_ptr<const LoadedTask>> t) {
      if (!t.ok()) {
        std::fprintf(stderr, "shrinkrl envs: %s\n",
                     std::string(t.status().message()).c_str());
        *exit_code = absl::IsInvalidArgument(t.status()) && !files->empty()
                         ? kExitUsage
                         : kExitFailure;
        return false;
      }
      tasks.push_back(*std::move(t));
      return true;
    };
    for (const std::string& file : *files) {
      if (!add(LoadedTask::LoadTaskFile(file))) return;
    }
    if (files->empty()) {
      for (const BuiltinTask& builtin : BuiltinTasks()) {
        if (!add(LoadedTask::Load(builtin.file.task.id()))) return;
      }
    }
    std::printf("%-26s %-28s %4s %4s %6s %10s %9s\n", "id", "gym_id", "obs",
                "act", "state", "frame_skip", "max_steps");
    for (const auto& task : tasks) {
      const TaskSpec& s = task->spec();
      std::printf("%-26s %-28s %4d %4d %6d %10d %9d\n", s.id.c_str(),
                  s.gym_id.empty() ? "-" : s.gym_id.c_str(), s.obs_dim,
                  s.act_dim, s.model_state_dim(), s.frame_skip,
                  s.max_episode_steps);
    }
    *exit_code = kExitOk;
  });
}

}  // namespace shrinkrl::cli
