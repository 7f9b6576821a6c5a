// The task layer's contract: what one MuJoCo task declares (spec, reset,
// observation, reward, termination) and the model-state functions the model
// server uses on imaginary states.
//
// A Task is stateless and immutable after construction, so one instance is
// shared by every environment of a process and by any thread. All per-episode
// state lives in the mjData and Rng that Env (common/envs/env.h) owns.
//
// Model state. Every task defines a flat "model state" vector s, the thing
// the dynamics model predicts: s = [observation (obs_dim) | extras
// (extra_dim)]. The observation is always the prefix, so an actor's chunk
// carries s as its observations plus the per-step extras (e.g. the absolute
// root x, unclipped velocities). r(s, a, s') and done(s') act on s alone —
// never on mjData — so they run on imaginary states unchanged.
#ifndef SHRINKRL_COMMON_ENVS_TASK_H_
#define SHRINKRL_COMMON_ENVS_TASK_H_

#include <mujoco/mujoco.h>

#include <span>
#include <string>
#include <vector>

#include "common/random.h"

namespace shrinkrl {

struct TaskSpec {
  std::string id;          // Our id, e.g. "hopper" (docs/design.md §8).
  std::string gym_id;      // e.g. "Hopper-v3"; may be empty.
  std::string model_file;  // The MJCF file's path.
  int obs_dim = 0;
  int act_dim = 0;
  int extra_dim = 0;  // Model-state entries beyond the observation.
  int frame_skip = 1;
  int max_episode_steps = 1000;
  // Whether the step that reaches max_episode_steps terminates (no
  // bootstrap) rather than truncates.
  bool time_limit_terminates = false;
  std::vector<double> act_low;  // Action range (actions are clipped).
  std::vector<double> act_high;
  // Indices into the model state of translation coordinates (absolute root
  // x, ...): the dynamics model predicts their change but never sees them as
  // inputs.
  std::vector<int> translation_indices;
  // The paper's batch size for the task (its Table 1: 500 for Reacher).
  int paper_batch_steps = 5000;
  // PPO-MBS imagines only from episodes' first states: the episodes are too
  // short for mid-episode starts (the paper's A.3.2, Reacher).
  bool imagine_from_first_states = false;

  int model_state_dim() const { return obs_dim + extra_dim; }
};

class Task {
 public:
  virtual ~Task() = default;

  virtual const TaskSpec& spec() const = 0;

  // Puts `data` into a fresh initial state: the model's qpos0 and zero
  // velocity perturbed by the task's reset distribution scaled by
  // `noise_scale` (1 = the Gym default; 0 = exactly qpos0, qvel 0), then
  // mj_forward. Draws only from `rng`.
  virtual void Reset(const mjModel* model, mjData* data, double noise_scale,
                     Rng& rng) const = 0;

  // Writes the model state s (size model_state_dim) of the current
  // simulator state. Observation = s[0 : obs_dim].
  virtual void EncodeModelState(const mjModel* model, const mjData* data,
                                std::span<double> state) const = 0;

  // r(s, a, s'): the reward of the step from model state `s` under the
  // (clipped) action `a` to `s_next`. `dt` = frame_skip * timestep.
  virtual double Reward(std::span<const double> s, std::span<const double> a,
                        std::span<const double> s_next, double dt) const = 0;

  // done(s'): whether `s_next` is terminal (never true for tasks that do not
  // terminate).
  virtual bool Terminated(std::span<const double> s_next) const = 0;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_ENVS_TASK_H_
