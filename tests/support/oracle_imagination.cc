#include "tests/support/oracle_imagination.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "common/envs/mujoco_errors.h"
#include "common/gaussian_policy.h"
#include "common/normalizer.h"
#include "common/random.h"

namespace shrinkrl::testing {
namespace {

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};

}  // namespace

absl::Status SetSimulatorState(const LoadedTask& task, const mjModel* model,
                               std::span<const double> s, mjData* data) {
  const TaskSpec& spec = task.spec();
  if (spec.id != "hopper") {
    return absl::UnimplementedError(absl::StrCat(
        "the oracle knows the model-state layout of hopper only, not '",
        spec.id, "'"));
  }
  // common/envs/assets/hopper.textproto: s = [qpos[1:6], clip(qvel), qpos[0],
  // qvel].
  constexpr int kNq = 6, kNv = 6, kRootX = 11, kQvel = 12;
  if (model->nq != kNq || model->nv != kNv ||
      static_cast<int>(s.size()) != spec.model_state_dim()) {
    return absl::InvalidArgumentError("hopper model or state of another shape");
  }
  mj_resetData(model, data);
  data->qpos[0] = s[kRootX];
  for (int i = 1; i < kNq; ++i) data->qpos[i] = s[i - 1];
  for (int i = 0; i < kNv; ++i) data->qvel[i] = s[kQvel + i];
  return CallMujoco("oracle: setting the state",
                    [&] { mj_forward(model, data); });
}

absl::StatusOr<std::vector<TrajectoryChunk>> OracleImagine(
    const LoadedTask& task, const PolicySnapshot& snapshot,
    const std::vector<TrajectoryChunk>& start_source,
    const OracleImagineOptions& options) {
  const TaskSpec& spec = task.spec();
  const int sd = spec.model_state_dim(), obs_dim = spec.obs_dim,
            act_dim = spec.act_dim;
  const int horizon = options.horizon;
  if ((options.num_rollouts <= 0 && options.num_steps <= 0) || horizon <= 0 ||
      horizon > spec.max_episode_steps) {
    return absl::InvalidArgumentError("oracle: bad num_steps or horizon");
  }
  // Start states: every real state with episode time <= T_max - T_p.
  std::vector<const double*> starts;
  std::vector<int> start_steps;
  for (const TrajectoryChunk& c : start_source) {
    for (int t = 0; t < c.length(); ++t) {
      const int limit =
          options.initial_states_only ? 0 : spec.max_episode_steps - horizon;
      if (c.episode_steps[t] <= limit) {
        starts.push_back(c.state(t));
        start_steps.push_back(c.episode_steps[t]);
      }
    }
  }
  if (starts.empty()) {
    return absl::FailedPreconditionError("oracle: no start state qualifies");
  }

  std::unique_ptr<mjModel, ModelDeleter> model(
      mj_copyModel(nullptr, task.model()));
  for (int i = 0; i < 3; ++i) model->opt.gravity[i] *= options.gravity_scale;
  std::unique_ptr<mjData, DataDeleter> data(mj_makeData(model.get()));

  GaussianPolicy<float> policy(obs_dim, act_dim, snapshot.hidden);
  RunningNormalizer normalizer(obs_dim);
  if (absl::Status s = LoadSnapshot(snapshot, &policy, &normalizer); !s.ok()) {
    return s;
  }
  const Task& t = task.task();
  const double dt = task.dt();
  Rng rng(options.seed);
  const int num_rollouts = options.num_rollouts > 0
                               ? options.num_rollouts
                               : (options.num_steps + horizon - 1) / horizon;
  std::vector<TrajectoryChunk> chunks;
  RowMatrix<float> obs(1, obs_dim), action;
  Mlp<float>::Workspace ws;
  std::vector<double> s(sd), s_next(sd), clipped(act_dim);
  for (int i = 0; i < num_rollouts; ++i) {
    const int pick = static_cast<int>(rng.UniformInt(starts.size()));
    std::copy_n(starts[pick], sd, s.begin());
    const int limit = options.num_rollouts > 0
                          ? horizon
                          : std::min(horizon, options.num_steps - i * horizon);
    TrajectoryChunk c;
    c.env_id = spec.id;
    c.actor_id = -1;
    c.env_index = i;
    c.policy_version = snapshot.version;
    c.state_dim = sd;
    c.act_dim = act_dim;
    c.states = s;
    if (absl::Status st = SetSimulatorState(task, model.get(), s, data.get());
        !st.ok()) {
      return st;
    }
    for (int step = 0; step < limit; ++step) {
      for (int j = 0; j < obs_dim; ++j) obs(0, j) = static_cast<float>(s[j]);
      normalizer.Normalize<float>(std::span<float>(obs.data(), obs.size()));
      policy.Mean(obs, &ws);
      policy.Sample(ws.output(), rng, &action);
      const float log_prob = policy.LogProb(ws.output(), action)(0);
      for (int j = 0; j < act_dim; ++j) {
        clipped[j] = std::clamp(static_cast<double>(action(0, j)),
                                spec.act_low[j], spec.act_high[j]);
        data->ctrl[j] = clipped[j];
      }
      std::memset(data->warning, 0, sizeof(data->warning));
      absl::Status st = CallMujoco("oracle: stepping", [&] {
        for (int k = 0; k < spec.frame_skip; ++k)
          mj_step(model.get(), data.get());
      });
      t.EncodeModelState(model.get(), data.get(), s_next);
      const bool finite =
          std::all_of(s_next.begin(), s_next.end(),
                      [](double v) { return std::isfinite(v); });
      if (!st.ok() || !finite) {
        c.truncated = true;  // End at the last good state (bootstrap).
        break;
      }
      for (int j = 0; j < act_dim; ++j) c.actions.push_back(action(0, j));
      c.log_probs.push_back(log_prob);
      c.rewards.push_back(options.reward_scale *
                          t.Reward(s, clipped, s_next, dt));
      c.episode_steps.push_back(start_steps[pick] + step);
      c.states.insert(c.states.end(), s_next.begin(), s_next.end());
      s.swap(s_next);
      if (t.Terminated(s)) {
        c.terminated = true;
        break;
      }
      if (c.length() >= limit) c.truncated = true;
    }
    if (c.length() == 0) continue;
    for (double r : c.rewards) c.episode_return += r;
    c.episode_length = c.length();
    chunks.push_back(std::move(c));
  }
  return chunks;
}

}  // namespace shrinkrl::testing
