#include "actor/evaluate.h"

#include <cmath>
#include <vector>

#include "common/status_macros.h"

namespace shrinkrl {

absl::StatusOr<EvalResult> EvaluatePolicy(
    std::shared_ptr<const LoadedTask> task, const PolicySnapshot& snapshot,
    int64_t num_steps, uint64_t seed) {
  GaussianPolicy<float> policy(snapshot.obs_dim, snapshot.act_dim);
  RunningNormalizer normalizer(snapshot.obs_dim);
  RETURN_IF_ERROR(LoadSnapshot(snapshot, &policy, &normalizer));
  const TaskSpec& spec = task->spec();
  Env env(task, seed, /*reset_noise_scale=*/1.0);
  std::vector<double> state(spec.model_state_dim()), next(state.size());
  RowMatrix<float> obs(1, spec.obs_dim);
  Mlp<float>::Workspace ws;
  std::vector<double> action(spec.act_dim);
  std::vector<double> returns;
  double episode_return = 0.0;
  env.Reset(state);
  EvalResult result;
  for (; result.steps < num_steps; ++result.steps) {
    for (int j = 0; j < spec.obs_dim; ++j) obs(0, j) = state[j];
    normalizer.Normalize<float>(std::span<float>(obs.data(), obs.size()));
    policy.Mean(obs, &ws);
    for (int j = 0; j < spec.act_dim; ++j) action[j] = ws.output()(0, j);
    const StepResult step = env.Step(action, next);
    if (!step.status.ok()) {
      // A simulator failure ends the episode where it stands.
      returns.push_back(episode_return);
      episode_return = 0.0;
      env.Reset(state);
      continue;
    }
    episode_return += step.reward;
    state.swap(next);
    if (step.terminated || step.truncated) {
      returns.push_back(episode_return);
      episode_return = 0.0;
      env.Reset(state);
    }
  }
  if (returns.empty()) returns.push_back(episode_return);
  double sum = 0.0, sq = 0.0;
  for (double r : returns) sum += r;
  result.episodes = static_cast<int>(returns.size());
  result.return_mean = sum / result.episodes;
  for (double r : returns)
    sq += (r - result.return_mean) * (r - result.return_mean);
  result.return_std = std::sqrt(sq / result.episodes);
  return result;
}

}  // namespace shrinkrl
