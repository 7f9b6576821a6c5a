// The learner's gRPC service (proto/learner.proto) and the batch source the
// training loop collects from when actors are separate processes.
//
// Flow control (docs/design.md §3–§4): for each version the service grants
// every subscribed actor ⌈B / N⌉ steps (--max-policy-lag 0) and the batch
// closes when it holds B steps and every live actor has delivered its grant;
// when an actor leaves mid-batch, the missing steps are granted to the others.
// With --max-policy-lag k > 0 actors collect without quotas and chunks up to
// k versions old are admitted. A grant belongs to one Subscribe stream: when
// the stream ends, what it still owed is granted again, so an actor that
// reconnects (with its old id or a new one) is granted its share afresh. A
// PushTrajectories stream belongs to one Subscribe stream too: its header
// must name a subscribed actor id, only one push stream per subscription is
// open at a time, and once that subscription ends its chunks are stale
// ("unsubscribed") and the push stream ends FAILED_PRECONDITION. The
// closed batch is ordered by actor id, each actor's chunks in the order it sent
// them — what the in-process run builds. What the open batch buffers is
// bounded (max_open_steps): a chunk past the bound is RESOURCE_EXHAUSTED.
//
// Thread-safety: RPC callbacks run on gRPC's threads; Collect and Finish on
// the training loop's thread. All shared state is under one mutex.
#ifndef SHRINKRL_LEARNER_RPC_LEARNER_SERVICE_H_
#define SHRINKRL_LEARNER_RPC_LEARNER_SERVICE_H_

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "common/envs/env.h"
#include "common/trajectory.h"
#include "learner/training_loop.h"
#include "proto/learner.grpc.pb.h"

namespace shrinkrl {

// The longest chunk admitted (the actor's --chunk-length limit).
inline constexpr int64_t kMaxChunkSteps = 100'000;

struct LearnerServiceOptions {
  std::string run_id;
  int batch_steps = 5000;
  int max_policy_lag = 0;
  // Actors to wait for before the first grants (so that the first batch is
  // split as it will be later).
  int min_actors = 1;
  // An actor that owes steps but sent nothing for this long is logged.
  absl::Duration silent_after = absl::Seconds(30);
  // The most steps the open batch buffers; a chunk that would pass it is
  // RESOURCE_EXHAUSTED (the actor reconnects after a backoff). 0: 4 ×
  // batch_steps + kMaxChunkSteps.
  int64_t max_open_steps = 0;
  // Every RPC must carry this token (rpc::Authorize); empty: none needed.
  std::string auth_token = {};
};

// The checks PushTrajectories applies to a stream's header and, before it
// looks at the batch, to each chunk (task, shapes, finiteness, actor id):
// pure, so tests and tests/fuzz call them without a server. CheckChunk
// returns the chunk converted from the wire.
absl::Status CheckStreamHeader(const LoadedTask& task,
                               const proto::StreamHeader& header);
absl::StatusOr<TrajectoryChunk> CheckChunk(const LoadedTask& task,
                                           const proto::StreamHeader& header,
                                           const proto::TrajectoryChunk& wire);

class LearnerService final : public proto::Learner::CallbackService,
                             public BatchSource {
 public:
  LearnerService(std::shared_ptr<const LoadedTask> task,
                 LearnerServiceOptions options);
  ~LearnerService() override;

  // BatchSource. CANCELLED once rpc::StopRequested().
  absl::StatusOr<CollectedBatch> Collect(
      const PolicySnapshot& snapshot) override;
  // Tells subscribers the run is over and waits (a few seconds at most)
  // for their streams to end.
  void Finish() override;
  // Ends every open stream (before the server shuts down).
  void Stop();
  // "chunks accepted A rejected R stale S (T steps); steps by actor 0=N ...".
  std::string Summary() const;
  // What Status answers, and the rejected and stale chunks by reason
  // (rejected: invalid, batch_full; stale: restarted, too_old,
  // batch_closed, superseded, unsubscribed), for --metrics-listen.
  struct Counters {
    proto::LearnerStatus status;
    std::map<std::string, int64_t> rejected_by_reason, stale_by_reason;
  };
  Counters counters() const ABSL_LOCKS_EXCLUDED(mu_);

  grpc::ServerWriteReactor<proto::PolicyUpdate>* Subscribe(
      grpc::CallbackServerContext* context,
      const proto::SubscribeRequest* request) override;
  grpc::ServerReadReactor<proto::PushRequest>* PushTrajectories(
      grpc::CallbackServerContext* context,
      proto::PushSummary* summary) override;
  grpc::ServerUnaryReactor* Status(grpc::CallbackServerContext* context,
                                   const proto::LearnerStatusRequest* request,
                                   proto::LearnerStatus* response) override;

 private:
  class Subscriber;
  class Pusher;
  struct Grant {
    int64_t granted = 0;   // Steps asked of the actor for this version.
    int64_t received = 0;  // Steps of this version accepted from it.
  };

  // Counts a call or stream refused with an error other than CANCELLED
  // (LearnerStatus.refused_calls); returns `status`.
  grpc::Status Refused(grpc::Status status) {
    if (!status.ok() && status.error_code() != grpc::StatusCode::CANCELLED) {
      refused_calls_.fetch_add(1);
    }
    return status;
  }
  // Subscribe bookkeeping; the update is sent under mu_.
  absl::Status AddSubscriber(Subscriber* s, const proto::SubscribeRequest& r)
      ABSL_LOCKS_EXCLUDED(mu_);
  void RemoveSubscriber(Subscriber* s) ABSL_LOCKS_EXCLUDED(mu_);
  // Ties a push stream with this (checked) header to its actor's live
  // subscription: that subscription's serial, FAILED_PRECONDITION when the
  // id is not subscribed, ALREADY_EXISTS when the subscription already has
  // a push stream. ReleasePush undoes it when the push stream ends.
  absl::StatusOr<int64_t> BindPush(const proto::StreamHeader& header)
      ABSL_LOCKS_EXCLUDED(mu_);
  void ReleasePush(int64_t subscription) ABSL_LOCKS_EXCLUDED(mu_);
  // Validates and files one chunk of the push stream bound to
  // `subscription`: true when admitted, false when stale; the error is the
  // stream's status.
  absl::StatusOr<bool> Offer(const proto::StreamHeader& header,
                             int64_t subscription,
                             const proto::TrajectoryChunk& chunk)
      ABSL_LOCKS_EXCLUDED(mu_);
  // Counts a dropped chunk of `steps` steps as stale for `reason`.
  void CountStale(const char* reason, int64_t steps)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Grants the steps the batch still lacks to the live actors.
  void Rebalance() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  proto::PolicyUpdate MakeUpdate(int actor_id, int64_t grant) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  bool BatchComplete() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  int64_t Outstanding() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void LogSilentActors() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const std::shared_ptr<const LoadedTask> task_;
  const LearnerServiceOptions options_;
  const int64_t max_open_steps_;

  mutable absl::Mutex mu_;
  absl::CondVar cv_;  // Signalled when chunks or subscribers change.
  bool published_ ABSL_GUARDED_BY(mu_) = false;   // A version is out.
  bool collecting_ ABSL_GUARDED_BY(mu_) = false;  // Its batch is open.
  bool granting_ ABSL_GUARDED_BY(mu_) = false;    // min_actors were reached.
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
  proto::Policy policy_ ABSL_GUARDED_BY(mu_);
  std::map<Subscriber*, int> subscribers_ ABSL_GUARDED_BY(mu_);  // -> id
  // Each live subscription's serial, by actor id, and the serials whose
  // subscription has a push stream open.
  std::map<int, int64_t> subscription_of_ ABSL_GUARDED_BY(mu_);
  std::set<int64_t> pushing_ ABSL_GUARDED_BY(mu_);
  int64_t last_subscription_ ABSL_GUARDED_BY(mu_) = 0;
  std::set<int> known_ids_ ABSL_GUARDED_BY(mu_);
  std::map<int, Grant> grants_ ABSL_GUARDED_BY(mu_);  // This version's.
  std::map<int, absl::Time> last_chunk_ ABSL_GUARDED_BY(mu_);
  std::set<int> said_silent_ ABSL_GUARDED_BY(mu_);
  std::set<int> said_rejected_ ABSL_GUARDED_BY(mu_);
  std::vector<TrajectoryChunk> open_ ABSL_GUARDED_BY(mu_);  // Admitted.
  int64_t open_steps_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t stale_since_batch_ ABSL_GUARDED_BY(mu_) = 0;
  absl::Time last_batch_log_ ABSL_GUARDED_BY(mu_) = absl::InfinitePast();
  // Counters for Status.
  int64_t iterations_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t env_steps_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t accepted_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t rejected_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t stale_chunks_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t stale_steps_ ABSL_GUARDED_BY(mu_) = 0;
  std::map<int, int64_t> steps_by_actor_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, int64_t> rejected_by_reason_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, int64_t> stale_by_reason_ ABSL_GUARDED_BY(mu_);
  std::atomic<int64_t> refused_calls_{0};
};

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_RPC_LEARNER_SERVICE_H_
