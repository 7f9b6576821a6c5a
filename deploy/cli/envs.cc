// `shrinkrl envs`: the registered tasks and their specs, one aligned line
// each after a header.
#include <cstdio>
#include <string>

#include "common/envs/task.h"
#include "common/envs/tasks.h"
#include "deploy/cli/commands.h"

namespace shrinkrl::cli {

void AddEnvsCommand(CLI::App& app, int* exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "envs",
      "List the tasks (--env ids) with observation and action dimensions, "
      "model-state dimension, frame skip and episode limit");
  cmd->callback([exit_code] {
    std::printf("%-26s %-28s %4s %4s %6s %10s %9s\n", "id", "gym_id", "obs",
                "act", "state", "frame_skip", "max_steps");
    for (const Task* task : AllTasks()) {
      const TaskSpec& s = task->spec();
      std::printf("%-26s %-28s %4d %4d %6d %10d %9d\n", s.id.c_str(),
                  s.gym_id.c_str(), s.obs_dim, s.act_dim, s.model_state_dim(),
                  s.frame_skip, s.max_episode_steps);
    }
    *exit_code = kExitOk;
  });
}

}  // namespace shrinkrl::cli
