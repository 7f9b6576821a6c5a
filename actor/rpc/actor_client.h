// The actor process's transport: subscribes to the learner's policy
// versions, steps an ActorCore under the newest one within the steps the
// learner granted (docs/design.md §4 flow control), and streams the chunks
// back. When the learner is away it retries with bounded exponential backoff,
// one log line per attempt; its environments keep their state across
// reconnects.
//
// Not thread-safe: one thread calls Run (it starts one reader thread per
// connection); live_summary alone may be called from any thread.
#ifndef SHRINKRL_ACTOR_RPC_ACTOR_CLIENT_H_
#define SHRINKRL_ACTOR_RPC_ACTOR_CLIENT_H_

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "actor/actor_core.h"
#include "actor/grant_quota.h"
#include "common/envs/env.h"
#include "common/rpc/security.h"
#include "proto/learner.pb.h"

namespace shrinkrl {

struct ActorClientOptions {
  std::string learner = "127.0.0.1:50051";
  int actor_id = -1;  // -1: the learner assigns one.
  int num_envs = 1;
  uint64_t seed = 0;
  double reset_noise_scale = 1.0;
  int chunk_length = 128;
  absl::Duration max_backoff = absl::Seconds(5);
  // Give up after this long without reaching the learner (0: never).
  absl::Duration give_up_after = absl::ZeroDuration();
  // TLS and the token of the channel to the learner.
  rpc::Security security;
};

struct ActorRunSummary {
  int actor_id = -1;
  int64_t steps = 0;  // Environment steps collected.
  int64_t chunks_sent = 0;
  int connections = 0;          // Sessions that received at least one version.
  int64_t policy_version = -1;  // Collected under now (-1: none yet).
};

class ActorClient {
 public:
  ActorClient(std::shared_ptr<const LoadedTask> task,
              ActorClientOptions options);

  // Runs until the learner says the run is over or a stop signal arrives
  // (OK), or the learner stays unreachable past give_up_after (UNAVAILABLE)
  // or refuses the actor (its error).
  absl::Status Run();
  const ActorRunSummary& summary() const { return summary_; }
  // A copy of summary() as of the last loop turn: safe from any thread
  // (for --metrics-listen).
  ActorRunSummary live_summary() const ABSL_LOCKS_EXCLUDED(live_mu_);

 private:
  struct Session;
  // One connection; returns how it ended.
  absl::Status RunSession(Session& session);
  // Applies the policy updates that arrived (waiting up to 100 ms for one
  // when nothing is owed); an error when the learner ended the stream or
  // sent a policy that does not fit.
  absl::Status TakeUpdates(Session& session);
  // Collects what the quota owes, at most one round, and writes its chunks.
  absl::Status PushRound(grpc::ClientWriter<proto::PushRequest>& writer);

  std::shared_ptr<const LoadedTask> task_;
  ActorClientOptions options_;
  std::unique_ptr<ActorCore> core_;  // Made once the id is known.
  GrantQuota quota_;                 // Of the current session.
  bool finished_ = false;
  ActorRunSummary summary_;
  mutable absl::Mutex live_mu_;
  ActorRunSummary live_ ABSL_GUARDED_BY(live_mu_);
};

}  // namespace shrinkrl

#endif  // SHRINKRL_ACTOR_RPC_ACTOR_CLIENT_H_
