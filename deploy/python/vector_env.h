// The core of the Python module (deploy/python/module.cc), without Python:
// num_envs Envs of one task stepped together on a ForkJoinPool, with
// Gymnasium 1.x's default "next-step" autoreset, and a trained policy's
// deterministic actions computed as the evaluator computes them.
//
// Not thread-safe: one caller at a time (the module holds a lock per
// object; the GIL is released while it steps).
#ifndef SHRINKRL_DEPLOY_PYTHON_VECTOR_ENV_H_
#define SHRINKRL_DEPLOY_PYTHON_VECTOR_ENV_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/envs/env.h"
#include "common/fork_join_pool.h"
#include "common/gaussian_policy.h"
#include "common/normalizer.h"
#include "common/policy_snapshot.h"

namespace shrinkrl::python {

class VectorEnv {
 public:
  // Env i is Env(task, seed + i, reset_noise_scale): the C++ Env, and
  // `shrinkrl replay --seed seed+i`, with the same seed. `num_threads` 0:
  // the machine's hardware threads; never more than num_envs.
  VectorEnv(std::shared_ptr<const LoadedTask> task, int num_envs, uint64_t seed,
            double reset_noise_scale, int num_threads);

  const TaskSpec& spec() const { return task_->spec(); }
  int num_envs() const { return static_cast<int>(envs_.size()); }
  int num_threads() const { return pool_.size(); }

  // Resets every env, first re-creating env i with seed + i when `seed` is
  // given; writes the observations, num_envs rows of obs_dim.
  void Reset(std::optional<uint64_t> seed, std::span<double> obs);

  // One step of each env with its row of `actions` (num_envs x act_dim,
  // clipped to the action range as Env clips it). An env whose episode
  // ended at the previous step is reset instead: its action is ignored and
  // it returns the reset observation, reward 0 and both flags false.
  // `failed[i]`: the simulator refused env i's step (a MuJoCo warning or a
  // non-finite state); it returns its last observation, reward 0 and
  // truncated, and is reset at the next step.
  void Step(std::span<const double> actions, std::span<double> obs,
            std::span<double> rewards, std::span<bool> terminated,
            std::span<bool> truncated, std::span<bool> failed);

 private:
  void StepOne(int i, std::span<const double> action, double* obs,
               double* reward, bool* terminated, bool* truncated, bool* failed);

  std::shared_ptr<const LoadedTask> task_;
  double reset_noise_scale_;
  std::vector<std::unique_ptr<Env>> envs_;
  std::vector<std::vector<double>> states_;  // Model state of each env.
  std::vector<char> ended_;                  // Reset at the next step.
  ForkJoinPool pool_;
};

// A trained policy's mean action, as the evaluator (actor/evaluate.cc)
// computes it: the observation in float, normalized with the snapshot's
// statistics, through the mean network one row at a time (a batched
// product may sum in another order).
class MeanPolicy {
 public:
  static absl::StatusOr<std::unique_ptr<MeanPolicy>> Create(
      const PolicySnapshot& snapshot);

  int obs_dim() const { return snapshot_.obs_dim; }
  int act_dim() const { return snapshot_.act_dim; }
  const PolicySnapshot& snapshot() const { return snapshot_; }
  // exp(log_std), the action noise of the stochastic policy.
  std::vector<double> action_std() const;

  // rows x obs_dim observations to rows x act_dim actions.
  void Act(std::span<const double> obs, std::span<double> actions);

 private:
  explicit MeanPolicy(const PolicySnapshot& snapshot);
  PolicySnapshot snapshot_;
  GaussianPolicy<float> policy_;
  RunningNormalizer normalizer_;
};

}  // namespace shrinkrl::python

#endif  // SHRINKRL_DEPLOY_PYTHON_VECTOR_ENV_H_
