// `shrinkrl train --in-process`: learner, model server and actors as
// components of one process with direct calls, deterministic for a seed.
// Writes the run directory of docs/design.md §6. One thread; not reentrant.
#ifndef SHRINKRL_LEARNER_IN_PROCESS_H_
#define SHRINKRL_LEARNER_IN_PROCESS_H_

#include <cstdio>
#include <memory>

#include "absl/status/status.h"
#include "common/envs/env.h"
#include "learner/config.h"
#include "learner/training_loop.h"
#include "model_server/model_server.h"

namespace shrinkrl {

// Runs training to config.steps() environment steps. Progress lines go to
// `progress` (may be null). Errors name the input that was wrong; an
// existing run directory is refused unless config.resume().
absl::Status RunInProcess(const TrainConfig& config, std::FILE* progress,
                          const EvalRecorderFactory& make_recorder = nullptr);

// The model server of a PPO-MBS run in one process: trained inline (sync),
// seeded from the run's seed, with the run's dynamics model (--dynamics-*).
ModelServerOptions InProcessModelServerOptions(const TrainConfig& config);

// The in-process actors: config.actors() ActorCores of config.envs_per_actor()
// environments, seeded by config.seed(), each collecting its quota of
// ⌈batch_steps / actors⌉ steps per Collect. Also for tools that need fresh
// on-policy batches of a checkpoint's policy (`shrinkrl gradient-study`).
std::unique_ptr<BatchSource> MakeLocalActors(
    const TrainConfig& config, std::shared_ptr<const LoadedTask> task);

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_IN_PROCESS_H_
