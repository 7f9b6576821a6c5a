// The built-in tasks: task files (common/envs/assets/<id>.textproto) built
// into the binary, in the order of docs/design.md §8, and the lookup by id
// ("hopper", a Gym id such as "Hopper-v3", any case). Thread-safe: the
// registry is immutable.
#ifndef SHRINKRL_COMMON_ENVS_TASKS_H_
#define SHRINKRL_COMMON_ENVS_TASKS_H_

#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "common/envs/file_task.h"

namespace shrinkrl {

struct BuiltinTask {
  ParsedTaskFile file;  // file.task.id() is the id.
};

// Every built-in task, in the order of docs/design.md §8.
const std::vector<BuiltinTask>& BuiltinTasks();

// The built-in task for `id` (our id or Gym id, case-insensitive), or
// INVALID_ARGUMENT listing the known ids.
absl::StatusOr<const BuiltinTask*> FindBuiltinTask(std::string_view id);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_ENVS_TASKS_H_
