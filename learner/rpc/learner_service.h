// The learner's gRPC service (proto/learner.proto) and the batch source the
// training loop collects from when actors are separate processes.
//
// Flow control (docs/design.md §3–§4): for each version the service grants
// every subscribed actor ⌈B / N⌉ steps (--max-policy-lag 0) and the batch
// closes when it holds B steps and every live actor has delivered its grant;
// when an actor leaves mid-batch, the missing steps are granted to the others,
// and so are those of a grant that has seen no chunk for --grant-timeout
// (that actor gets no new grant until it pushes again).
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
// That bookkeeping is a BatchBook (batch_book.h); this class adds the
// streams, the waiting and the sending.
//
// Thread-safety: RPC callbacks run on gRPC's threads; Collect and Finish on
// the training loop's thread. All shared state (the book included) is under
// one mutex.
#ifndef SHRINKRL_LEARNER_RPC_LEARNER_SERVICE_H_
#define SHRINKRL_LEARNER_RPC_LEARNER_SERVICE_H_

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "common/envs/env.h"
#include "learner/rpc/batch_book.h"
#include "learner/training_loop.h"
#include "proto/learner.grpc.pb.h"

namespace shrinkrl {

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
  std::string Summary() const ABSL_LOCKS_EXCLUDED(mu_);
  // What Status answers, and the rejected and stale chunks by reason
  // (BatchBook::Counters), for --metrics-listen.
  using Counters = BatchBook::Counters;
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

  // Counts a call or stream refused with an error other than CANCELLED
  // (LearnerStatus.refused_calls); returns `status`.
  grpc::Status Refused(grpc::Status status) {
    if (!status.ok() && status.error_code() != grpc::StatusCode::CANCELLED) {
      refused_calls_.fetch_add(1);
    }
    return status;
  }
  // Subscribe bookkeeping; the first update is sent under mu_.
  absl::Status AddSubscriber(Subscriber* s, const proto::SubscribeRequest& r)
      ABSL_LOCKS_EXCLUDED(mu_);
  void RemoveSubscriber(Subscriber* s) ABSL_LOCKS_EXCLUDED(mu_);
  // BatchBook's, under mu_; Offer checks the chunk before it takes the lock.
  absl::StatusOr<int64_t> BindPush(const proto::StreamHeader& header)
      ABSL_LOCKS_EXCLUDED(mu_);
  void ReleasePush(int64_t subscription) ABSL_LOCKS_EXCLUDED(mu_);
  absl::StatusOr<bool> Offer(const proto::StreamHeader& header,
                             int64_t subscription,
                             const proto::TrajectoryChunk& chunk)
      ABSL_LOCKS_EXCLUDED(mu_);
  // Sends each update to the subscriber of its actor id.
  void SendLocked(const std::vector<proto::PolicyUpdate>& updates)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const std::shared_ptr<const LoadedTask> task_;
  const LearnerServiceOptions options_;

  mutable absl::Mutex mu_;
  absl::CondVar cv_;  // Signalled when chunks or subscribers change.
  BatchBook book_ ABSL_GUARDED_BY(mu_);
  std::map<Subscriber*, int> subscribers_ ABSL_GUARDED_BY(mu_);  // -> id
  std::atomic<int64_t> refused_calls_{0};
};

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_RPC_LEARNER_SERVICE_H_
