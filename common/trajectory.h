// A trajectory chunk: consecutive steps of one episode of one environment,
// produced by one policy version. Actors produce them (real steps), the
// model server produces them (imaginary steps); the learner consumes both
// the same way. A chunk never spans two episodes, so states[0..T] are
// consecutive model states and every transition (states[t], actions[t],
// states[t+1]) is real.
//
// Plain data; no invariants beyond those Validate checks.
#ifndef SHRINKRL_COMMON_TRAJECTORY_H_
#define SHRINKRL_COMMON_TRAJECTORY_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace shrinkrl {

struct TrajectoryChunk {
  std::string env_id;
  int32_t actor_id = 0;
  int32_t env_index = 0;       // Environment within the actor.
  int64_t policy_version = 0;  // The version whose policy chose actions.
  int32_t state_dim = 0;       // Model-state size (obs_dim + extra_dim).
  int32_t act_dim = 0;
  // (T + 1) x state_dim raw (unnormalized) model states, row-major; the
  // observation is the prefix of each row. The last row is the state after
  // the last step (on truncation: the final state before any reset).
  std::vector<double> states;
  std::vector<double> actions;         // T x act_dim: the unclipped samples.
  std::vector<double> log_probs;       // T: log pi_version(a_t | s_t).
  std::vector<double> rewards;         // T
  std::vector<int32_t> episode_steps;  // T: episode time of states[t].
  bool terminated = false;  // The last step reached a terminal state.
  bool truncated = false;   // The last step hit the episode limit.
  // Set when the chunk ends its episode (terminated or truncated): the
  // undiscounted return and length of the whole episode.
  double episode_return = 0.0;
  int32_t episode_length = 0;

  int length() const { return static_cast<int>(rewards.size()); }
  bool ends_episode() const { return terminated || truncated; }
  const double* state(int t) const { return states.data() + t * state_dim; }
  const double* action(int t) const { return actions.data() + t * act_dim; }
};

// Checks sizes, finiteness and flags against the expected dimensions;
// the error says which field is wrong and what was expected.
absl::Status ValidateChunk(const TrajectoryChunk& chunk, int state_dim,
                           int act_dim);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_TRAJECTORY_H_
