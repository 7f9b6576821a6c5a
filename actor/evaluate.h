// Evaluation of a policy snapshot: the deterministic (mean) policy on fresh
// environments, either for a budget of environment steps (docs/design.md §4
// "Evaluation") or for a number of whole episodes (`shrinkrl eval`).
// Self-contained; thread-safe across calls.
#ifndef SHRINKRL_ACTOR_EVALUATE_H_
#define SHRINKRL_ACTOR_EVALUATE_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "common/envs/env.h"
#include "common/policy_snapshot.h"

namespace shrinkrl {

struct EvalResult {
  double return_mean = 0.0;
  double return_std = 0.0;  // Population std over finished episodes.
  int episodes = 0;         // Finished episodes (an unfinished last one is
                            // not counted, unless none finished).
  int64_t steps = 0;
  // Per counted episode, in the order they ran.
  std::vector<double> returns;
  std::vector<int> lengths;
};

// Runs episodes one after another until `num_steps` environment steps are
// used. Resets draw from `seed` with the task's default reset noise.
absl::StatusOr<EvalResult> EvaluatePolicy(
    std::shared_ptr<const LoadedTask> task, const PolicySnapshot& snapshot,
    int64_t num_steps, uint64_t seed);

// Sees the environment at the start of every episode (`step` 0, after the
// reset) and after every step (`step` = steps so far, `episode_return` the
// return so far); `episode` counts from 0. For watching: it changes nothing.
using EpisodeObserver = std::function<void(const Env& env, int episode,
                                           int step, double episode_return)>;

// Runs exactly `num_episodes` (>= 1) whole episodes. An episode ends when the
// task terminates or truncates it, on a simulator failure, or after
// `max_episode_steps` steps when that is > 0 (it can only shorten the task's
// own limit). Same seed, same resets: the result is a function of
// (snapshot, seed).
absl::StatusOr<EvalResult> EvaluateEpisodes(
    std::shared_ptr<const LoadedTask> task, const PolicySnapshot& snapshot,
    int num_episodes, uint64_t seed, int max_episode_steps = 0,
    const EpisodeObserver& observer = nullptr);

}  // namespace shrinkrl

#endif  // SHRINKRL_ACTOR_EVALUATE_H_
