// What the fuzz targets share: the task they check inputs against and a
// small model server, built once per process (a failure here is a broken
// set-up, reported by SHRINKRL_CHECK, not a finding).
#ifndef SHRINKRL_TESTS_FUZZ_FUZZ_UTIL_H_
#define SHRINKRL_TESTS_FUZZ_FUZZ_UTIL_H_

#include <google/protobuf/stubs/logging.h>

#include <memory>

#include "common/check.h"
#include "common/envs/env.h"
#include "common/trajectory.h"
#include "model_server/model_server.h"

namespace shrinkrl::fuzz {

// Protobuf logs every string field with invalid UTF-8 it parses: most
// fuzz inputs. Discarded, so the logs show findings.
inline const bool kQuietProtobuf =
    (google::protobuf::SetLogHandler(nullptr), true);

// Hopper: 11 observations, 3 actions.
inline const std::shared_ptr<const LoadedTask>& Task() {
  static const auto* const task = [] {
    auto loaded = LoadedTask::Load("hopper");
    SHRINKRL_CHECK(loaded.ok(), "fuzz set-up: cannot load hopper");
    return new std::shared_ptr<const LoadedTask>(*std::move(loaded));
  }();
  return *task;
}

// A chunk that passes ValidateChunk: `steps` steps from episode time 0,
// small made-up values.
inline TrajectoryChunk MakeChunk(int steps, int actor_id) {
  const TaskSpec& spec = Task()->spec();
  TrajectoryChunk c;
  c.env_id = spec.id;
  c.actor_id = actor_id;
  c.state_dim = spec.model_state_dim();
  c.act_dim = spec.act_dim;
  for (int i = 0; i < (steps + 1) * c.state_dim; ++i) {
    c.states.push_back(0.01 * (i % 7) - 0.02);
  }
  c.actions.assign(steps * c.act_dim, 0.1);
  c.log_probs.assign(steps, -1.0);
  c.rewards.assign(steps, 1.0);
  for (int t = 0; t < steps; ++t) c.episode_steps.push_back(t);
  return c;
}

// A model server small enough to train in milliseconds (hidden {8}, 256
// transitions), in sync mode; `trained`: after one training on a chunk.
inline std::unique_ptr<ModelServer> SmallModelServer(bool trained) {
  ModelServerOptions o;
  o.buffer_capacity = 256;
  o.train_every = 1;
  o.reset_every = 1;
  o.train_subset = 64;
  o.epochs = 1;
  o.batch_size = 16;
  o.model.hidden = {8};
  o.sync_model = true;
  auto server = ModelServer::Create(Task(), o);
  SHRINKRL_CHECK(server.ok(), "fuzz set-up: cannot create a model server");
  if (trained) {
    SHRINKRL_CHECK((*server)->AddTransitions(MakeChunk(40, 0)).ok() &&
                       (*server)->OnPolicyIteration(0).ok() &&
                       (*server)->Status().has_model,
                   "fuzz set-up: the model server did not train");
  }
  return *std::move(server);
}

}  // namespace shrinkrl::fuzz

#endif  // SHRINKRL_TESTS_FUZZ_FUZZ_UTIL_H_
