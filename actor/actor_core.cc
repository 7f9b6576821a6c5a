#include "actor/actor_core.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "common/check.h"
#include "common/state_codec.h"
#include "common/status_macros.h"

namespace shrinkrl {

namespace {

// `status` with "<where>: " before its message.
absl::Status Prefixed(const std::string& where, absl::Status status) {
  if (status.ok()) return status;
  return absl::Status(status.code(),
                      absl::StrCat(where, ": ", status.message()));
}

}  // namespace

ActorCore::ActorCore(std::shared_ptr<const LoadedTask> task,
                     ActorOptions options)
    : task_(std::move(task)),
      options_(options),
      policy_(task_->spec().obs_dim, task_->spec().act_dim),
      normalizer_(task_->spec().obs_dim) {
  const Rng root(options_.seed);
  for (int e = 0; e < options_.num_envs; ++e) {
    const uint64_t key = static_cast<uint64_t>(options_.actor_id) * 1024 + e;
    const uint64_t env_seed = root.Fork(2 * key).Next();
    Slot slot;
    slot.env =
        std::make_unique<Env>(task_, env_seed, options_.reset_noise_scale);
    slot.noise = root.Fork(2 * key + 1);
    slot.state.resize(task_->spec().model_state_dim());
    slots_.push_back(std::move(slot));
  }
  for (int e = 0; e < num_envs(); ++e) {
    StartEpisode(slots_[e]);
    OpenChunk(slots_[e], e);
  }
}

void ActorCore::StartEpisode(Slot& slot) {
  slot.env->Reset(slot.state);
  slot.episode_return = 0.0;
}

void ActorCore::OpenChunk(Slot& slot, int env_index) {
  const TaskSpec& spec = task_->spec();
  TrajectoryChunk& c = slot.chunk;
  c = TrajectoryChunk{};
  c.env_id = spec.id;
  c.actor_id = options_.actor_id;
  c.env_index = env_index;
  c.policy_version = version_;
  c.state_dim = spec.model_state_dim();
  c.act_dim = spec.act_dim;
  c.states.assign(slot.state.begin(), slot.state.end());
}

void ActorCore::CloseChunk(Slot& slot, std::vector<TrajectoryChunk>& out) {
  if (slot.chunk.length() > 0) out.push_back(std::move(slot.chunk));
}

absl::Status ActorCore::SetPolicy(const PolicySnapshot& snapshot) {
  // The dimensions first: they size what is built below.
  if (snapshot.obs_dim != task_->spec().obs_dim ||
      snapshot.act_dim != task_->spec().act_dim) {
    return absl::InvalidArgumentError(
        "policy snapshot dimensions do not match the actor's task");
  }
  GaussianPolicy<float> policy(snapshot.obs_dim, snapshot.act_dim);
  RunningNormalizer normalizer(snapshot.obs_dim);
  absl::Status status = LoadSnapshot(snapshot, &policy, &normalizer);
  if (!status.ok()) return status;
  policy_ = std::move(policy);
  normalizer_ = std::move(normalizer);
  version_ = snapshot.version;
  for (int e = 0; e < num_envs(); ++e) {
    CloseChunk(slots_[e], pending_);
    OpenChunk(slots_[e], e);
  }
  return absl::OkStatus();
}

std::vector<TrajectoryChunk> ActorCore::Collect(int steps_per_env) {
  SHRINKRL_CHECK(version_ >= 0, "Collect before SetPolicy");
  const TaskSpec& spec = task_->spec();
  const int n = num_envs(), obs_dim = spec.obs_dim, act_dim = spec.act_dim;
  std::vector<TrajectoryChunk> out = std::move(pending_);
  pending_.clear();
  RowMatrix<float> obs(n, obs_dim);
  Mlp<float>::Workspace ws;
  std::vector<double> action(act_dim);
  Eigen::VectorXf noise(act_dim);
  const Eigen::VectorXf std = policy_.log_std().array().exp();
  for (int t = 0; t < steps_per_env; ++t) {
    for (int e = 0; e < n; ++e) {
      for (int j = 0; j < obs_dim; ++j) obs(e, j) = slots_[e].state[j];
    }
    normalizer_.Normalize<float>(std::span<float>(obs.data(), obs.size()));
    policy_.Mean(obs, &ws);
    const RowMatrix<float>& mean = ws.output();
    for (int e = 0; e < n; ++e) {
      Slot& slot = slots_[e];
      for (int j = 0; j < act_dim; ++j) {
        noise(j) = static_cast<float>(slot.noise.Normal());
        action[j] = mean(e, j) + std(j) * noise(j);
      }
      // log N(a; mean, std) = -0.5 |noise|^2 - sum log std - d/2 log 2 pi.
      const double log_prob = -0.5 * noise.squaredNorm() -
                              policy_.log_std().sum() -
                              0.5 * act_dim * std::log(2.0 * M_PI);
      const int episode_step = slot.env->elapsed_steps();
      std::vector<double> next(slot.state.size());
      const StepResult result = slot.env->Step(action, next);
      if (!result.status.ok()) {
        // The step is unusable: end the chunk at the last good state (a
        // cut, so GAE bootstraps) and start a new episode.
        ++failed_steps_;
        CloseChunk(slot, out);
        StartEpisode(slot);
        OpenChunk(slot, e);
        continue;
      }
      TrajectoryChunk& c = slot.chunk;
      c.actions.insert(c.actions.end(), action.begin(), action.end());
      c.log_probs.push_back(log_prob);
      c.rewards.push_back(result.reward);
      c.episode_steps.push_back(episode_step);
      c.states.insert(c.states.end(), next.begin(), next.end());
      slot.state = std::move(next);
      slot.episode_return += result.reward;
      if (result.terminated || result.truncated) {
        c.terminated = result.terminated;
        c.truncated = result.truncated;
        c.episode_return = slot.episode_return;
        c.episode_length = episode_step + 1;
        CloseChunk(slot, out);
        StartEpisode(slot);
        OpenChunk(slot, e);
      } else if (c.length() >= options_.chunk_length) {
        CloseChunk(slot, out);
        OpenChunk(slot, e);
      }
    }
  }
  // Every returned step belongs to this version: close what is open.
  for (int e = 0; e < n; ++e) {
    CloseChunk(slots_[e], out);
    OpenChunk(slots_[e], e);
  }
  return out;
}

void ActorCore::SaveTo(const std::string& prefix,
                       proto::Checkpoint* checkpoint) const {
  proto::ActorState& s = (*checkpoint->mutable_actors())[prefix];
  s.Clear();
  s.set_policy_version(version_);
  s.set_failed_steps(failed_steps_);
  for (const Slot& slot : slots_) {
    SHRINKRL_CHECK(slot.chunk.length() == 0 && pending_.empty(),
                   "ActorCore::SaveTo between Collect calls only");
    proto::ActorEnvState& e = *s.add_envs();
    *e.mutable_sim() = slot.env->SaveState();
    *e.mutable_noise() = slot.noise.ToProto();
    e.mutable_state()->Add(slot.state.begin(), slot.state.end());
    e.set_episode_return(slot.episode_return);
  }
}

absl::Status ActorCore::LoadFrom(const std::string& prefix,
                                 const proto::Checkpoint& checkpoint) {
  const auto it = checkpoint.actors().find(prefix);
  RETURN_IF_ERROR(it != checkpoint.actors().end()
                      ? LoadState(prefix, it->second)
                      : LoadLegacyBlobs(prefix, checkpoint));
  pending_.clear();
  for (int e = 0; e < num_envs(); ++e) OpenChunk(slots_[e], e);
  return absl::OkStatus();
}

absl::Status ActorCore::LoadState(const std::string& prefix,
                                  const proto::ActorState& s) {
  if (s.envs_size() != num_envs()) {
    return absl::InvalidArgumentError(
        absl::StrCat(prefix, " has ", s.envs_size(), " environments, expected ",
                     num_envs()));
  }
  const int sd = task_->spec().model_state_dim();
  for (int e = 0; e < num_envs(); ++e) {
    if (s.envs(e).state_size() != sd) {
      return absl::InvalidArgumentError(
          absl::StrCat(prefix, "/env", e, ": state has ",
                       s.envs(e).state_size(), " entries, expected ", sd));
    }
  }
  for (int e = 0; e < num_envs(); ++e) {
    const proto::ActorEnvState& from = s.envs(e);
    Slot& slot = slots_[e];
    const std::string p = absl::StrCat(prefix, "/env", e);
    RETURN_IF_ERROR(Prefixed(p, slot.env->RestoreState(from.sim())));
    RETURN_IF_ERROR(Prefixed(p, slot.noise.FromProto(from.noise())));
    slot.state.assign(from.state().begin(), from.state().end());
    slot.episode_return = from.episode_return();
  }
  version_ = s.policy_version();
  failed_steps_ = s.failed_steps();
  return absl::OkStatus();
}

absl::Status ActorCore::LoadLegacyBlobs(const std::string& prefix,
                                        const proto::Checkpoint& checkpoint) {
  ASSIGN_OR_RETURN(const std::vector<int64_t> header,
                   internal::GetWords(checkpoint, prefix + "/header", 3));
  if (header[2] != num_envs()) {
    return absl::InvalidArgumentError(absl::StrCat(
        prefix, " has ", header[2], " environments, expected ", num_envs()));
  }
  const int sd = task_->spec().model_state_dim();
  for (int e = 0; e < num_envs(); ++e) {
    Slot& slot = slots_[e];
    const std::string p = absl::StrCat(prefix, "/env", e);
    ASSIGN_OR_RETURN(const std::string sim,
                     internal::GetBlob(checkpoint, p + "/sim"));
    RETURN_IF_ERROR(slot.env->RestoreLegacyState(sim));
    ASSIGN_OR_RETURN(const std::string noise,
                     internal::GetBlob(checkpoint, p + "/noise"));
    RETURN_IF_ERROR(slot.noise.Deserialize(noise));
    ASSIGN_OR_RETURN(slot.state,
                     internal::GetDoubles(checkpoint, p + "/state", sd));
    ASSIGN_OR_RETURN(const std::vector<double> ret,
                     internal::GetDoubles(checkpoint, p + "/return", 1));
    slot.episode_return = ret[0];
  }
  version_ = header[0];
  failed_steps_ = header[1];
  return absl::OkStatus();
}

}  // namespace shrinkrl
