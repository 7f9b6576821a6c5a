// An oracle "dynamics model" for PPO-MBS tests: imaginary rollouts produced
// by the REAL simulator through the same chunk interface as
// ModelServer::Imagine (start states drawn from real states, the snapshot's
// policy sampled on normalized observations, unclipped actions and their
// log-probs stored, rewards and termination from the task on model states).
// Deliberate biases (wrong gravity, scaled rewards) make negative controls.
// Stateless free function; thread-safe (it owns every mjData it uses).
#ifndef SHRINKRL_TESTS_SUPPORT_ORACLE_IMAGINATION_H_
#define SHRINKRL_TESTS_SUPPORT_ORACLE_IMAGINATION_H_

#include <cstdint>
#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "common/envs/env.h"
#include "common/policy_snapshot.h"
#include "common/trajectory.h"

namespace shrinkrl::testing {

struct OracleImagineOptions {
  // As ImagineRequest: ceil(num_steps / horizon) rollouts of at most
  // `horizon` steps, the last one shortened so the total is num_steps when
  // nothing terminates.
  int num_steps = 2000;
  int horizon = 30;
  uint64_t seed = 0;
  // If > 0, exactly this many rollouts instead (each up to `horizon`).
  int num_rollouts = 0;
  // Start from episode-initial states only (episode time 0), as the model
  // server does for Reacher; with horizon = max_episode_steps every rollout
  // is then a whole on-policy episode.
  bool initial_states_only = false;
  // Biases for negative controls: 1 = the faithful simulator.
  double gravity_scale = 1.0;  // Multiplies the model's gravity vector.
  double reward_scale = 1.0;   // Multiplies every imaginary reward.
};

// Sets `data`'s qpos/qvel from model state `s` and calls mj_forward.
// Supported for tasks whose model state holds the full simulator state
// (hopper); UNIMPLEMENTED otherwise.
absl::Status SetSimulatorState(const LoadedTask& task, const mjModel* model,
                               std::span<const double> s, mjData* data);

// Rollouts of `policy` in the real simulator from start states drawn
// uniformly from the states of `start_source` (each chunk's states[t] for
// t < length, with episode time <= max_episode_steps - horizon, or 0). Chunks
// have actor_id -1, env_index = rollout index, policy_version =
// policy.version; a rollout ends terminated at done(s'), truncated at its
// horizon (or before a step MuJoCo could not simulate).
absl::StatusOr<std::vector<TrajectoryChunk>> OracleImagine(
    const LoadedTask& task, const PolicySnapshot& policy,
    const std::vector<TrajectoryChunk>& start_source,
    const OracleImagineOptions& options);

}  // namespace shrinkrl::testing

#endif  // SHRINKRL_TESTS_SUPPORT_ORACLE_IMAGINATION_H_
