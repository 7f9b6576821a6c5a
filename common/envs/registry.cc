#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/envs/tasks.h"

namespace shrinkrl {
namespace {

// Built once, never freed: tasks are stateless and referenced for the
// lifetime of the process (LoadedTask keeps raw pointers to them).
std::vector<const Task*>* BuildRegistry() {
  auto* tasks = new std::vector<const Task*>;
  // docs/design.md §8 order.
  tasks->push_back(MakeHopperTask().release());
  tasks->push_back(MakeWalker2dTask().release());
  tasks->push_back(MakeHalfCheetahTask().release());
  tasks->push_back(MakeSwimmerTask().release());
  tasks->push_back(MakeReacherTask().release());
  tasks->push_back(MakeAntTask().release());
  tasks->push_back(MakeHumanoidTask().release());
  tasks->push_back(MakePusherTask().release());
  tasks->push_back(MakeInvertedPendulumTask().release());
  tasks->push_back(MakeInvertedDoublePendulumTask().release());
  // Other tasks are added here by their authors.
  return tasks;
}

}  // namespace

const std::vector<const Task*>& AllTasks() {
  static const std::vector<const Task*>* const tasks = BuildRegistry();
  return *tasks;
}

absl::StatusOr<const Task*> FindTask(std::string_view id) {
  const std::string wanted = absl::AsciiStrToLower(std::string(id));
  std::vector<std::string> known;
  for (const Task* task : AllTasks()) {
    const TaskSpec& spec = task->spec();
    if (wanted == absl::AsciiStrToLower(spec.id) ||
        wanted == absl::AsciiStrToLower(spec.gym_id)) {
      return task;
    }
    known.push_back(absl::StrCat(spec.id, " (", spec.gym_id, ")"));
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown task '", std::string(id),
                   "'; expected one of: ", absl::StrJoin(known, ", ")));
}

}  // namespace shrinkrl
