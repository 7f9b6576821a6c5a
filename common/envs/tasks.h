// Factories of the built-in tasks (one .cc file per task) and the registry
// that maps ids (docs/design.md §8: "hopper", Gym ids such as "Hopper-v3", any
// case) to them. Thread-safe: the registry is immutable.
#ifndef SHRINKRL_COMMON_ENVS_TASKS_H_
#define SHRINKRL_COMMON_ENVS_TASKS_H_

#include <memory>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "common/envs/task.h"

namespace shrinkrl {

std::unique_ptr<Task> MakeHopperTask();
std::unique_ptr<Task> MakeWalker2dTask();
std::unique_ptr<Task> MakeHalfCheetahTask();
std::unique_ptr<Task> MakeSwimmerTask();
std::unique_ptr<Task> MakeReacherTask();
std::unique_ptr<Task> MakeAntTask();
std::unique_ptr<Task> MakeHumanoidTask();
std::unique_ptr<Task> MakePusherTask();
std::unique_ptr<Task> MakeInvertedPendulumTask();
std::unique_ptr<Task> MakeInvertedDoublePendulumTask();

// Every registered task, in the order of docs/design.md §8.
const std::vector<const Task*>& AllTasks();

// The task for `id` (our id or Gym id, case-insensitive), or INVALID_ARGUMENT
// listing the known ids.
absl::StatusOr<const Task*> FindTask(std::string_view id);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_ENVS_TASKS_H_
