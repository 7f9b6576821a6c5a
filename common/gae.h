// Generalized advantage estimation, GAE(lambda, gamma), over one stream of
// consecutive steps of one environment, distinguishing termination (no
// bootstrap) from truncation and rollout cuts (bootstrap from V(s_T)).
// Pure function; thread-safe.
#ifndef SHRINKRL_COMMON_GAE_H_
#define SHRINKRL_COMMON_GAE_H_

#include <cstdint>
#include <span>

namespace shrinkrl {

struct GaeStep {
  double reward = 0.0;
  double value = 0.0;        // V(s_t).
  double next_value = 0.0;   // V(s_{t+1}): for the last step of an episode,
                             // V of its final observation (used on truncation).
  bool terminated = false;   // s_{t+1} is terminal: no bootstrap.
  bool segment_end = false;  // The episode ended here (terminated or
                             // truncated) or the rollout was cut: advantages
                             // do not flow back across this step.
};

// advantages[t] = sum_k (gamma lambda)^k delta_{t+k} within a segment, with
// delta_t = r_t + gamma (1 - terminated_t) next_value_t - value_t;
// returns[t] = advantages[t] + value_t (the value-function target).
void ComputeGae(std::span<const GaeStep> steps, double gamma, double lambda,
                std::span<double> advantages, std::span<double> returns);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_GAE_H_
