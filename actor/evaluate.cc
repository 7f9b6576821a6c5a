#include "actor/evaluate.h"

#include <cmath>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/status_macros.h"

namespace shrinkrl {
namespace {

// Steps the mean policy, one episode after another, until `done(result,
// steps_in_episode)` says stop. Both public entry points share this loop so
// that the step-budget and episode-count evaluations act identically.
template <typename Stop, typename Cut>
absl::StatusOr<EvalResult> RunMeanPolicy(
    const std::shared_ptr<const LoadedTask>& task,
    const PolicySnapshot& snapshot, uint64_t seed, Stop stop, Cut cut,
    const EpisodeObserver& observer = nullptr) {
  GaussianPolicy<float> policy(snapshot.obs_dim, snapshot.act_dim);
  RunningNormalizer normalizer(snapshot.obs_dim);
  RETURN_IF_ERROR(LoadSnapshot(snapshot, &policy, &normalizer));
  const TaskSpec& spec = task->spec();
  if (snapshot.obs_dim != spec.obs_dim || snapshot.act_dim != spec.act_dim) {
    return absl::InvalidArgumentError(
        absl::StrCat("policy snapshot has obs ", snapshot.obs_dim, " act ",
                     snapshot.act_dim, " but task '", spec.id, "' has obs ",
                     spec.obs_dim, " act ", spec.act_dim));
  }
  Env env(task, seed, /*reset_noise_scale=*/1.0);
  std::vector<double> state(spec.model_state_dim()), next(state.size());
  RowMatrix<float> obs(1, spec.obs_dim);
  Mlp<float>::Workspace ws;
  std::vector<double> action(spec.act_dim);
  double episode_return = 0.0;
  int episode_steps = 0;
  env.Reset(state);
  EvalResult result;
  auto end_episode = [&] {
    result.returns.push_back(episode_return);
    result.lengths.push_back(episode_steps);
    episode_return = 0.0;
    episode_steps = 0;
    env.Reset(state);
  };
  while (!stop(result)) {
    const int episode = static_cast<int>(result.returns.size());
    if (observer && episode_steps == 0) observer(env, episode, 0, 0.0);
    for (int j = 0; j < spec.obs_dim; ++j) obs(0, j) = state[j];
    normalizer.Normalize<float>(std::span<float>(obs.data(), obs.size()));
    policy.Mean(obs, &ws);
    for (int j = 0; j < spec.act_dim; ++j) action[j] = ws.output()(0, j);
    const StepResult step = env.Step(action, next);
    ++result.steps;
    ++episode_steps;
    if (!step.status.ok()) {
      // A simulator failure ends the episode where it stands.
      end_episode();
      continue;
    }
    episode_return += step.reward;
    state.swap(next);
    if (observer) observer(env, episode, episode_steps, episode_return);
    if (step.terminated || step.truncated || cut(episode_steps)) end_episode();
  }
  if (result.returns.empty()) {
    result.returns.push_back(episode_return);
    result.lengths.push_back(episode_steps);
  }
  double sum = 0.0, sq = 0.0;
  for (double r : result.returns) sum += r;
  result.episodes = static_cast<int>(result.returns.size());
  result.return_mean = sum / result.episodes;
  for (double r : result.returns)
    sq += (r - result.return_mean) * (r - result.return_mean);
  result.return_std = std::sqrt(sq / result.episodes);
  return result;
}

}  // namespace

absl::StatusOr<EvalResult> EvaluatePolicy(
    std::shared_ptr<const LoadedTask> task, const PolicySnapshot& snapshot,
    int64_t num_steps, uint64_t seed) {
  return RunMeanPolicy(
      task, snapshot, seed,
      [num_steps](const EvalResult& r) { return r.steps >= num_steps; },
      [](int) { return false; });
}

absl::StatusOr<EvalResult> EvaluateEpisodes(
    std::shared_ptr<const LoadedTask> task, const PolicySnapshot& snapshot,
    int num_episodes, uint64_t seed, int max_episode_steps,
    const EpisodeObserver& observer) {
  if (num_episodes < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("episodes must be >= 1, got ", num_episodes));
  }
  return RunMeanPolicy(
      task, snapshot, seed,
      [num_episodes](const EvalResult& r) {
        return static_cast<int>(r.returns.size()) >= num_episodes;
      },
      [max_episode_steps](int steps) {
        return max_episode_steps > 0 && steps >= max_episode_steps;
      },
      observer);
}

}  // namespace shrinkrl
