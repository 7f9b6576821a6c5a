#include "common/wire.h"

namespace shrinkrl {
namespace {

template <typename T, typename Repeated>
void Assign(const std::vector<T>& from, Repeated* to) {
  to->Assign(from.begin(), from.end());
}

template <typename T, typename Repeated>
std::vector<T> ToVector(const Repeated& from) {
  return std::vector<T>(from.begin(), from.end());
}

}  // namespace

void ToProto(const TrajectoryChunk& chunk, proto::TrajectoryChunk* out) {
  out->set_env_id(chunk.env_id);
  out->set_actor_id(chunk.actor_id);
  out->set_env_index(chunk.env_index);
  out->set_policy_version(chunk.policy_version);
  out->set_state_dim(chunk.state_dim);
  out->set_act_dim(chunk.act_dim);
  Assign(chunk.states, out->mutable_states());
  Assign(chunk.actions, out->mutable_actions());
  Assign(chunk.log_probs, out->mutable_log_probs());
  Assign(chunk.rewards, out->mutable_rewards());
  Assign(chunk.episode_steps, out->mutable_episode_steps());
  out->set_terminated(chunk.terminated);
  out->set_truncated(chunk.truncated);
  out->set_episode_return(chunk.episode_return);
  out->set_episode_length(chunk.episode_length);
}

TrajectoryChunk FromProto(const proto::TrajectoryChunk& chunk) {
  TrajectoryChunk c;
  c.env_id = chunk.env_id();
  c.actor_id = chunk.actor_id();
  c.env_index = chunk.env_index();
  c.policy_version = chunk.policy_version();
  c.state_dim = chunk.state_dim();
  c.act_dim = chunk.act_dim();
  c.states = ToVector<double>(chunk.states());
  c.actions = ToVector<double>(chunk.actions());
  c.log_probs = ToVector<double>(chunk.log_probs());
  c.rewards = ToVector<double>(chunk.rewards());
  c.episode_steps = ToVector<int32_t>(chunk.episode_steps());
  c.terminated = chunk.terminated();
  c.truncated = chunk.truncated();
  c.episode_return = chunk.episode_return();
  c.episode_length = chunk.episode_length();
  return c;
}

void ToProto(const PolicySnapshot& snapshot, proto::Policy* out) {
  out->set_version(snapshot.version);
  out->set_obs_dim(snapshot.obs_dim);
  out->set_act_dim(snapshot.act_dim);
  Assign(snapshot.hidden, out->mutable_hidden());
  Assign(snapshot.params, out->mutable_params());
  *out->mutable_obs_normalizer() = snapshot.obs_normalizer;
}

PolicySnapshot FromProto(const proto::Policy& policy) {
  PolicySnapshot s;
  s.version = policy.version();
  s.obs_dim = policy.obs_dim();
  s.act_dim = policy.act_dim();
  s.hidden = ToVector<int>(policy.hidden());
  s.params = ToVector<float>(policy.params());
  s.obs_normalizer = policy.obs_normalizer();
  return s;
}

}  // namespace shrinkrl
