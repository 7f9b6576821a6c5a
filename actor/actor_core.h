// The actor's logic without transport: `num_envs` environments of one task
// stepped in lockstep with one batched policy inference per step, producing
// trajectory chunks (at most `chunk_length` steps, never across episodes).
//
// Environments continue across policy versions (episodes are not cut when
// the policy changes); a chunk holds steps of exactly one version. Not
// thread-safe: one thread drives an ActorCore.
//
// Determinism: environment e of actor `actor_id` draws resets from
// Rng(seed).Fork(2 * key) and action noise from Rng(seed).Fork(2 * key + 1),
// key = actor_id * 1024 + e, so the same seed and policy sequence give the
// same chunks however actors are scheduled.
#ifndef SHRINKRL_ACTOR_ACTOR_CORE_H_
#define SHRINKRL_ACTOR_ACTOR_CORE_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "common/envs/env.h"
#include "common/gaussian_policy.h"
#include "common/normalizer.h"
#include "common/policy_snapshot.h"
#include "common/random.h"
#include "common/trajectory.h"
#include "proto/checkpoint.pb.h"

namespace shrinkrl {

struct ActorOptions {
  int actor_id = 0;
  int num_envs = 1;
  uint64_t seed = 0;
  double reset_noise_scale = 1.0;
  int chunk_length = 128;
};

class ActorCore {
 public:
  ActorCore(std::shared_ptr<const LoadedTask> task, ActorOptions options);

  // Installs a new policy version; open chunks of the previous version are
  // closed (cut) first and returned by the next Collect.
  absl::Status SetPolicy(const PolicySnapshot& snapshot);

  // Steps every environment `steps_per_env` times under the current policy
  // and returns the chunks completed meanwhile, including those cut at the
  // end so that every returned step belongs to the current version.
  std::vector<TrajectoryChunk> Collect(int steps_per_env);

  // Exact state between Collect calls (environments, RNG streams, current
  // states, episode returns, version), as the proto::ActorState
  // checkpoint->actors()[prefix] (LoadFrom also reads the blobs
  // "<prefix>/..." that commit ccfa45b and before wrote); an ActorCore of
  // the same task and options restored from it continues bit for bit.
  // Errors name the missing or malformed entry.
  void SaveTo(const std::string& prefix, proto::Checkpoint* checkpoint) const;
  absl::Status LoadFrom(const std::string& prefix,
                        const proto::Checkpoint& checkpoint);

  int64_t policy_version() const { return version_; }
  // Steps that failed inside MuJoCo (the env was reset; see env.h).
  int64_t failed_steps() const { return failed_steps_; }
  int num_envs() const { return static_cast<int>(slots_.size()); }

 private:
  struct Slot {
    std::unique_ptr<Env> env;
    Rng noise;
    std::vector<double> state;  // Current model state.
    TrajectoryChunk chunk;      // Open chunk (possibly empty).
    double episode_return = 0.0;
  };

  // LoadFrom's two sources: the typed state, and the blobs of commit
  // ccfa45b and before.
  absl::Status LoadState(const std::string& prefix, const proto::ActorState& s);
  absl::Status LoadLegacyBlobs(const std::string& prefix,
                               const proto::Checkpoint& checkpoint);
  void StartEpisode(Slot& slot);
  void OpenChunk(Slot& slot, int env_index);
  // Moves the slot's chunk to `out` if it has steps.
  void CloseChunk(Slot& slot, std::vector<TrajectoryChunk>& out);

  std::shared_ptr<const LoadedTask> task_;
  ActorOptions options_;
  std::vector<Slot> slots_;
  GaussianPolicy<float> policy_;
  RunningNormalizer normalizer_;
  int64_t version_ = -1;
  int64_t failed_steps_ = 0;
  std::vector<TrajectoryChunk> pending_;  // Cut by SetPolicy.
};

}  // namespace shrinkrl

#endif  // SHRINKRL_ACTOR_ACTOR_CORE_H_
