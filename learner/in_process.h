// `shrinkrl train --in-process`: learner, model server and actors as
// components of one process with direct calls, deterministic for a seed.
// Writes the run directory of docs/design.md §6. One thread; not reentrant.
#ifndef SHRINKRL_LEARNER_IN_PROCESS_H_
#define SHRINKRL_LEARNER_IN_PROCESS_H_

#include <cstdio>

#include "absl/status/status.h"
#include "learner/config.h"

namespace shrinkrl {

// Runs training to config.steps environment steps. Progress lines go to
// `progress` (may be null). Errors name the input that was wrong; an
// existing run directory is refused unless config.resume.
absl::Status RunInProcess(const TrainConfig& config, std::FILE* progress);

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_IN_PROCESS_H_
