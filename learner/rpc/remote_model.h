// The training loop's ModelClient over gRPC: a proto::ModelServer stub for a
// `shrinkrl-model-server` at --model-server. Every call has a deadline;
// calls that find the server UNAVAILABLE (starting, restarting) are retried
// with backoff for a bounded time, other errors return at once with the
// address in the message. Thread-safe (the stub is; the one flag that
// changes is atomic).
#ifndef SHRINKRL_LEARNER_RPC_REMOTE_MODEL_H_
#define SHRINKRL_LEARNER_RPC_REMOTE_MODEL_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "common/rpc/security.h"
#include "learner/training_loop.h"
#include "proto/model_server.grpc.pb.h"

namespace shrinkrl {

// The main checkpoint's ModelServerRef, or what the blobs of commit
// ccfa45b and before ("model_snapshot", "no_model_state") said; unset
// (STATE_NOT_SET) when it holds neither.
proto::ModelServerRef ModelServerRefOf(const proto::Checkpoint& main);

class RemoteModel final : public ModelClient {
 public:
  // Connects to the model server at `address` (HOST:PORT) serving `env_id`,
  // waiting up to `max_wait` for it to answer; UNAVAILABLE after that,
  // naming the address and --model-server. FAILED_PRECONDITION when it
  // serves another task. The channel uses `security` (TLS, the token).
  // Later calls retry an unavailable server for `call_retry`; once one ran
  // out of retries, the next calls try once each until one is answered.
  static absl::StatusOr<std::unique_ptr<RemoteModel>> Create(
      const std::string& address, const std::string& env_id,
      absl::Duration max_wait = absl::Minutes(5),
      const rpc::Security& security = {},
      absl::Duration call_retry = absl::Seconds(30));

  absl::StatusOr<std::vector<TrajectoryChunk>> Imagine(
      const ImagineRequest& request) override;
  absl::Status AddIteration(
      int64_t iteration, const std::vector<TrajectoryChunk>& chunks) override;
  absl::StatusOr<ModelServerStatus> Status() override;
  // Snapshot RPC; the id goes to main->model_server().snapshot_id().
  absl::Status Save(int64_t iteration, proto::Checkpoint* main) override;
  absl::Status Restore(const proto::Checkpoint& main) override;

  const std::string& address() const { return address_; }

 private:
  RemoteModel(std::string address, std::string env_id,
              absl::Duration call_retry, const rpc::Security& security);

  // Runs `attempt` (one RPC with a fresh context whose deadline is
  // `deadline`) until it succeeds, fails with something other than
  // UNAVAILABLE, or call_retry_ passed (at once while unreachable_); the
  // error names the call and the address.
  absl::Status Call(
      const char* name, absl::Duration deadline,
      const std::function<grpc::Status(grpc::ClientContext*)>& attempt);
  absl::StatusOr<proto::ModelStatus> StatusOnce(absl::Duration deadline);

  const std::string address_;
  const std::string env_id_;
  const absl::Duration call_retry_;
  std::atomic<bool> unreachable_{false};  // The last call ran out of retries.
  std::unique_ptr<proto::ModelServer::Stub> stub_;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_RPC_REMOTE_MODEL_H_
