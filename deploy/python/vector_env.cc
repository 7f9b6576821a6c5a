#include "deploy/python/vector_env.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "common/status_macros.h"

namespace shrinkrl::python {

VectorEnv::VectorEnv(std::shared_ptr<const LoadedTask> task, int num_envs,
                     uint64_t seed, double reset_noise_scale, int num_threads)
    : task_(std::move(task)),
      reset_noise_scale_(reset_noise_scale),
      ended_(num_envs, 1),
      pool_(std::min(ResolveThreads(num_threads), num_envs)) {
  for (int i = 0; i < num_envs; ++i) {
    envs_.push_back(std::make_unique<Env>(task_, seed + i, reset_noise_scale));
    states_.emplace_back(task_->spec().model_state_dim());
  }
}

void VectorEnv::Reset(std::optional<uint64_t> seed, std::span<double> obs) {
  const int obs_dim = spec().obs_dim;
  pool_.Run(num_envs(), [&](int i, int) {
    if (seed.has_value()) {
      envs_[i] = std::make_unique<Env>(task_, *seed + i, reset_noise_scale_);
    }
    envs_[i]->Reset(states_[i]);
    ended_[i] = 0;
    std::copy_n(states_[i].data(), obs_dim, obs.data() + i * obs_dim);
  });
}

void VectorEnv::StepOne(int i, std::span<const double> action, double* obs,
                        double* reward, bool* terminated, bool* truncated,
                        bool* failed) {
  *reward = 0.0;
  *terminated = *truncated = *failed = false;
  std::vector<double>& state = states_[i];
  if (ended_[i]) {
    envs_[i]->Reset(state);
    ended_[i] = 0;
  } else {
    thread_local std::vector<double> next;
    next.resize(state.size());
    const StepResult r = envs_[i]->Step(action, next);
    if (r.status.ok()) {
      state.swap(next);
      *reward = r.reward;
      *terminated = r.terminated;
      *truncated = r.truncated;
    } else {
      *truncated = *failed = true;
    }
    ended_[i] = *terminated || *truncated;
  }
  std::copy_n(state.data(), spec().obs_dim, obs);
}

void VectorEnv::Step(std::span<const double> actions, std::span<double> obs,
                     std::span<double> rewards, std::span<bool> terminated,
                     std::span<bool> truncated, std::span<bool> failed) {
  const int obs_dim = spec().obs_dim, act_dim = spec().act_dim;
  pool_.Run(num_envs(), [&](int i, int) {
    StepOne(i, actions.subspan(i * act_dim, act_dim), &obs[i * obs_dim],
            &rewards[i], &terminated[i], &truncated[i], &failed[i]);
  });
}

absl::StatusOr<std::unique_ptr<MeanPolicy>> MeanPolicy::Create(
    const PolicySnapshot& snapshot) {
  RETURN_IF_ERROR(CheckSnapshotShape(snapshot));
  std::unique_ptr<MeanPolicy> p(new MeanPolicy(snapshot));
  RETURN_IF_ERROR(LoadSnapshot(snapshot, &p->policy_, &p->normalizer_));
  return p;
}

MeanPolicy::MeanPolicy(const PolicySnapshot& snapshot)
    : snapshot_(snapshot),
      policy_(snapshot.obs_dim, snapshot.act_dim, snapshot.hidden),
      normalizer_(snapshot.obs_dim) {}

std::vector<double> MeanPolicy::action_std() const {
  std::vector<double> s(act_dim());
  for (int j = 0; j < act_dim(); ++j) s[j] = std::exp(policy_.log_std()(j));
  return s;
}

void MeanPolicy::Act(std::span<const double> obs, std::span<double> actions) {
  const int rows = static_cast<int>(obs.size()) / obs_dim();
  RowMatrix<float> row(1, obs_dim());
  Mlp<float>::Workspace ws;
  for (int r = 0; r < rows; ++r) {
    for (int j = 0; j < obs_dim(); ++j) row(0, j) = obs[r * obs_dim() + j];
    normalizer_.Normalize<float>(std::span<float>(row.data(), row.size()));
    policy_.Mean(row, &ws);
    for (int j = 0; j < act_dim(); ++j) {
      actions[r * act_dim() + j] = ws.output()(0, j);
    }
  }
}

}  // namespace shrinkrl::python
