// The gRPC ModelServer service (proto/model_server.proto): a thin adapter
// over the transport-free ModelServer core, which it owns, with snapshots in
// its own state directory. Calls that may block run on worker pools owned
// by the service, so gRPC's callback threads only validate and hand over:
// the learner's control calls (AddTransitions, Snapshot, Restore) on one,
// rollouts on another, so that no number of Imagine calls delays them.
// At most kMaxImagineCalls Imagine calls are in progress (queued or
// running); more are RESOURCE_EXHAUSTED at once.
//
// Thread-safety: the service is called by gRPC from any thread. It must
// outlive the grpc::Server it is registered with (shut the server down
// first); its destructor finishes the queued work.
#ifndef SHRINKRL_MODEL_SERVER_RPC_MODEL_SERVICE_H_
#define SHRINKRL_MODEL_SERVER_RPC_MODEL_SERVICE_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "common/envs/env.h"
#include "common/trajectory.h"
#include "model_server/model_server.h"
#include "model_server/model_state_files.h"
#include "proto/model_server.grpc.pb.h"

namespace shrinkrl {

// At most this many chunks travel in one ImaginedChunks message.
inline constexpr int kImaginedChunksPerMessage = 64;
inline constexpr int kMaxImagineCalls = 4;

// Threads that run submitted work in order of submission. The destructor
// runs what is still queued (each item finishes an RPC), then joins.
class WorkerPool {
 public:
  explicit WorkerPool(int threads);
  ~WorkerPool();
  void Submit(std::function<void()> work) ABSL_LOCKS_EXCLUDED(mu_);

 private:
  void Loop() ABSL_LOCKS_EXCLUDED(mu_);

  absl::Mutex mu_;
  absl::CondVar cv_;
  std::deque<std::function<void()>> queue_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

// The checks AddTransitions applies to a request's chunks before it changes
// anything (task, shapes, finiteness): the chunks converted from the wire,
// or the error naming the first bad one. Pure, for tests and tests/fuzz.
absl::StatusOr<std::vector<TrajectoryChunk>> CheckTransitions(
    const TaskSpec& spec, const proto::AddTransitionsRequest& request);

// The Imagine request for the core from the wire, after the service's own
// check (the task); the core's Imagine checks the rest before any work.
absl::StatusOr<ImagineRequest> FromWire(const TaskSpec& spec,
                                        const proto::ImagineRequest& request);

class ModelService final : public proto::ModelServer::CallbackService {
 public:
  // `core` serves `task`; snapshots go to `state_dir` (which must exist),
  // which keeps the newest three and, with keep_every > 0, those of every
  // iteration that is a multiple of keep_every. Every RPC must carry
  // `auth_token` (rpc::Authorize); empty: none needed.
  ModelService(std::shared_ptr<const LoadedTask> task,
               std::unique_ptr<ModelServer> core, std::string state_dir,
               std::string auth_token = "", int64_t keep_every = 0);
  ~ModelService() override;
  ModelService(const ModelService&) = delete;
  ModelService& operator=(const ModelService&) = delete;

  grpc::ServerUnaryReactor* AddTransitions(
      grpc::CallbackServerContext* context,
      const proto::AddTransitionsRequest* request,
      proto::AddTransitionsReply* reply) override;
  grpc::ServerWriteReactor<proto::ImaginedChunks>* Imagine(
      grpc::CallbackServerContext* context,
      const proto::ImagineRequest* request) override;
  grpc::ServerUnaryReactor* Status(grpc::CallbackServerContext* context,
                                   const proto::ModelStatusRequest* request,
                                   proto::ModelStatus* reply) override;
  grpc::ServerUnaryReactor* Snapshot(grpc::CallbackServerContext* context,
                                     const proto::SnapshotRequest* request,
                                     proto::SnapshotReply* reply) override;
  grpc::ServerUnaryReactor* Restore(grpc::CallbackServerContext* context,
                                    const proto::RestoreRequest* request,
                                    proto::RestoreReply* reply) override;

  // The snapshot file of `id` in the state directory.
  std::string SnapshotPath(const std::string& id) const;

  // At start, before serving: restores the newest readable snapshot of the
  // state directory, so that a model server restarted in the middle of a
  // run (kill -9, a crash) serves its last model again at once, and
  // returns its id ("" when there is none; each newer unreadable one is
  // logged and skipped). FAILED_PRECONDITION naming the file when the
  // snapshot is of another task or model shape. The learner's next call
  // decides what the restored state is: a Restore replaces it, an
  // iteration after it continues from it, and an iteration at or before it
  // (a new run in a used --state-dir) is refused, so that neither run's
  // snapshots are pruned by the other's.
  absl::StatusOr<std::string> RestoreNewest();

  // For the Imagine reactor: a place among the kMaxImagineCalls in
  // progress (false: none left), its release, and the rollout workers.
  bool AdmitImagine();
  void ReleaseImagine() { imagine_in_progress_.fetch_sub(1); }
  // Counts a call answered with an error other than CANCELLED
  // (ModelStatus.refused_calls); returns `status`.
  grpc::Status Refused(grpc::Status status) {
    if (status.error_code() != grpc::StatusCode::CANCELLED && !status.ok()) {
      refused_calls_.fetch_add(1);
    }
    return status;
  }
  void SubmitImagine(std::function<void()> work) {
    imagine_workers_.Submit(std::move(work));
  }
  ModelServer& core() { return *core_; }
  int64_t refused_calls() const { return refused_calls_.load(); }
  int imagine_in_progress() const { return imagine_in_progress_.load(); }
  const TaskSpec& spec() const { return task_->spec(); }

 private:
  // The bodies the workers run; each returns the RPC's status.
  absl::Status DoAddTransitions(const proto::AddTransitionsRequest& request,
                                proto::AddTransitionsReply* reply);
  absl::Status DoSnapshot(const proto::SnapshotRequest& request,
                          proto::SnapshotReply* reply);
  absl::Status DoRestore(const proto::RestoreRequest& request);

  const std::shared_ptr<const LoadedTask> task_;
  const std::unique_ptr<ModelServer> core_;
  const std::string state_dir_;
  const std::string auth_token_;
  ModelStateFiles files_;  // The snapshots in state_dir_.

  // The learner's iteration sequence: its last iteration as this process
  // knows it, from AddTransitions, Snapshot or Restore; the next
  // AddTransitions must be the one after it, so a client cannot jump the
  // sequence past the learner's (and have every real iteration refused).
  // Unset in a fresh process, which takes any first iteration after its
  // state's, for a model server restarted in the middle of a run.
  absl::Mutex sequence_mu_;
  std::optional<int64_t> learner_iteration_ ABSL_GUARDED_BY(sequence_mu_);
  // The snapshot RestoreNewest restored, until the learner's first call.
  std::string restored_at_start_ ABSL_GUARDED_BY(sequence_mu_);
  // An AddTransitions was refused as not of the run that wrote that state.
  bool other_run_ ABSL_GUARDED_BY(sequence_mu_) = false;
  // The core's state before the last AddTransitions' training (what a
  // Snapshot of that iteration writes without waiting for the training).
  absl::Mutex before_mu_;
  std::unique_ptr<proto::Checkpoint> before_ ABSL_GUARDED_BY(before_mu_);
  int64_t before_iteration_ ABSL_GUARDED_BY(before_mu_) = -1;
  // Rate limit of the AddTransitions progress line.
  absl::Mutex log_mu_;
  absl::Time last_log_ ABSL_GUARDED_BY(log_mu_) = absl::InfinitePast();
  int64_t added_since_log_ ABSL_GUARDED_BY(log_mu_) = 0;

  std::atomic<int> imagine_in_progress_{0};
  std::atomic<int64_t> refused_calls_{0};
  // Last, so that they finish their queued work while the rest is alive.
  WorkerPool control_workers_{2};
  WorkerPool imagine_workers_{2};
};

}  // namespace shrinkrl

#endif  // SHRINKRL_MODEL_SERVER_RPC_MODEL_SERVICE_H_
