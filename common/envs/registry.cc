#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/check.h"
#include "common/envs/builtin_task_files.h"
#include "common/envs/tasks.h"

namespace shrinkrl {
namespace {

// Built once, never freed: referenced for the lifetime of the process.
const std::vector<BuiltinTask>* BuildRegistry() {
  auto* tasks = new std::vector<BuiltinTask>;
  for (const internal::BuiltinTaskFile& f : internal::kBuiltinTaskFiles) {
    absl::StatusOr<ParsedTaskFile> parsed = ParseTaskFile(f.text, f.name);
    SHRINKRL_CHECK(parsed.ok(), parsed.status().ToString().c_str());
    tasks->push_back(BuiltinTask{*std::move(parsed)});
  }
  return tasks;
}

}  // namespace

const std::vector<BuiltinTask>& BuiltinTasks() {
  static const std::vector<BuiltinTask>* const tasks = BuildRegistry();
  return *tasks;
}

absl::StatusOr<const BuiltinTask*> FindBuiltinTask(std::string_view id) {
  const std::string wanted = absl::AsciiStrToLower(std::string(id));
  std::vector<std::string> known;
  for (const BuiltinTask& builtin : BuiltinTasks()) {
    const proto::Task& task = builtin.file.task;
    if (wanted == absl::AsciiStrToLower(task.id()) ||
        (task.has_gym_id() && wanted == absl::AsciiStrToLower(task.gym_id()))) {
      return &builtin;
    }
    known.push_back(absl::StrCat(task.id(), " (", task.gym_id(), ")"));
  }
  return absl::InvalidArgumentError(absl::StrCat(
      "unknown task '", std::string(id), "'; expected one of: ",
      absl::StrJoin(known, ", "), ", or a task file with --task FILE"));
}

}  // namespace shrinkrl
