// Data for the model server's tests: real transitions, chunks of a task's
// Env driven by uniformly random actions (drawn a little beyond the action
// range, so clipping matters), cut like an actor cuts them; and random
// rows. Header-only.
#ifndef SHRINKRL_TESTS_MODEL_SERVER_TEST_DATA_H_
#define SHRINKRL_TESTS_MODEL_SERVER_TEST_DATA_H_

#include <memory>
#include <vector>

#include "common/envs/env.h"
#include "common/mlp.h"
#include "common/random.h"
#include "common/trajectory.h"

namespace shrinkrl::testing {

// About `num_steps` real steps of `task` (whole chunks of at most
// `chunk_length` steps, never spanning episodes).
inline std::vector<TrajectoryChunk> RandomActionChunks(
    std::shared_ptr<const LoadedTask> task, int num_steps, uint64_t seed,
    int chunk_length = 128) {
  const TaskSpec& spec = task->spec();
  const int sd = spec.model_state_dim(), ad = spec.act_dim;
  Env env(task, seed, 1.0);
  Rng rng(seed + 1000);
  std::vector<double> state(sd), next(sd), action(ad);
  std::vector<TrajectoryChunk> chunks;
  int steps = 0;
  bool need_reset = true;
  while (steps < num_steps) {
    if (need_reset) env.Reset(state);
    need_reset = false;
    TrajectoryChunk c;
    c.env_id = spec.id;
    c.state_dim = sd;
    c.act_dim = ad;
    c.states = state;
    while (c.length() < chunk_length) {
      for (int j = 0; j < ad; ++j) {
        action[j] = rng.Uniform(1.2 * spec.act_low[j], 1.2 * spec.act_high[j]);
      }
      const int t = env.elapsed_steps();
      const StepResult r = env.Step(action, next);
      if (!r.status.ok()) {
        need_reset = true;
        break;
      }
      c.actions.insert(c.actions.end(), action.begin(), action.end());
      c.log_probs.push_back(0.0);
      c.rewards.push_back(r.reward);
      c.episode_steps.push_back(t);
      c.states.insert(c.states.end(), next.begin(), next.end());
      state = next;
      if (r.terminated || r.truncated) {
        c.terminated = r.terminated;
        c.truncated = r.truncated;
        c.episode_length = t + 1;
        need_reset = true;
        break;
      }
    }
    if (c.length() == 0) continue;
    steps += c.length();
    chunks.push_back(std::move(c));
  }
  return chunks;
}

// A rows x cols matrix of independent normal draws times `scale`.
inline RowMatrix<double> RandomRows(int rows, int cols, Rng& rng,
                                    double scale) {
  RowMatrix<double> m(rows, cols);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) m(i, j) = scale * rng.Normal();
  }
  return m;
}

}  // namespace shrinkrl::testing

#endif  // SHRINKRL_TESTS_MODEL_SERVER_TEST_DATA_H_
