#include "learner/rpc/remote_model.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/rpc/rpc.h"
#include "common/status_macros.h"
#include "common/wire.h"

namespace shrinkrl {
namespace {

// Sync-mode training runs inside AddTransitions, and Snapshot and Restore
// wait for a training in flight: they get the long deadline.
constexpr absl::Duration kTrainingDeadline = absl::Minutes(10);
constexpr absl::Duration kImagineDeadline = absl::Minutes(5);
constexpr absl::Duration kShortDeadline = absl::Minutes(1);
// One readiness probe while waiting for the server to come up.
constexpr absl::Duration kProbeDeadline = absl::Seconds(5);

bool ServerNotReady(const grpc::Status& status) {
  return status.error_code() == grpc::StatusCode::UNAVAILABLE ||
         status.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED;
}

}  // namespace

RemoteModel::RemoteModel(std::string address, std::string env_id,
                         absl::Duration call_retry,
                         const rpc::Security& security)
    : address_(std::move(address)),
      env_id_(std::move(env_id)),
      call_retry_(call_retry),
      stub_(proto::ModelServer::NewStub(rpc::MakeChannel(address_, security))) {
}

absl::StatusOr<std::unique_ptr<RemoteModel>> RemoteModel::Create(
    const std::string& address, const std::string& env_id,
    absl::Duration max_wait, const rpc::Security& security,
    absl::Duration call_retry) {
  RETURN_IF_ERROR(rpc::CheckAddress("--model-server", address, false));
  std::unique_ptr<RemoteModel> model(
      new RemoteModel(address, env_id, call_retry, security));
  rpc::Backoff backoff;
  const absl::Time give_up = absl::Now() + max_wait;
  for (;;) {
    const absl::Duration left = give_up - absl::Now();
    grpc::ClientContext context;
    context.set_deadline(rpc::Deadline(
        std::max(std::min(kProbeDeadline, left), absl::Milliseconds(100))));
    proto::ModelStatus status;
    const grpc::Status s =
        model->stub_->Status(&context, proto::ModelStatusRequest(), &status);
    if (s.ok()) {
      if (status.env_id() != env_id) {
        return absl::FailedPreconditionError(absl::StrCat(
            "the model server at ", address, " (--model-server) serves '",
            status.env_id(), "', this run trains '", env_id,
            "'; start it with --env ", env_id));
      }
      return model;
    }
    if (!ServerNotReady(s)) {
      return absl::Status(
          rpc::FromGrpc(s).code(),
          absl::StrCat("model server at ", address,
                       " (--model-server): Status: ", s.error_message()));
    }
    const absl::Duration wait = backoff.Next();
    if (absl::Now() + wait > give_up) {
      return absl::UnavailableError(absl::StrCat(
          "no model server answered at ", address, " within ",
          absl::FormatDuration(max_wait), " (last error: ", s.error_message(),
          "); start shrinkrl-model-server there or point --model-server at "
          "a running one"));
    }
    rpc::Log("model server at %s not ready (%s); retrying in %s", address,
             s.error_message(), absl::FormatDuration(wait));
    if (rpc::SleepUnlessStopped(wait)) {
      return absl::CancelledError(absl::StrCat(
          "stopped while waiting for the model server at ", address));
    }
  }
}

absl::Status RemoteModel::Call(
    const char* name, absl::Duration deadline,
    const std::function<grpc::Status(grpc::ClientContext*)>& attempt) {
  rpc::Backoff backoff;
  // Once the retries of a call ran out, later calls try once each until
  // one is answered, so that an iteration does not wait again per call.
  const absl::Duration retry =
      unreachable_.load() ? absl::ZeroDuration() : call_retry_;
  const absl::Time give_up = absl::Now() + retry;
  for (;;) {
    grpc::ClientContext context;
    context.set_deadline(rpc::Deadline(deadline));
    const grpc::Status s = attempt(&context);
    if (s.error_code() != grpc::StatusCode::UNAVAILABLE) {
      unreachable_.store(false);  // Answered, if only with an error.
      if (s.ok()) return absl::OkStatus();
      return absl::Status(rpc::FromGrpc(s).code(),
                          absl::StrCat("model server at ", address_, ": ", name,
                                       ": ", s.error_message()));
    }
    const absl::Duration wait = backoff.Next();
    if (absl::Now() + wait > give_up) {
      unreachable_.store(true);
      return absl::UnavailableError(absl::StrCat(
          "model server at ", address_, ": ", name, " unavailable after ",
          absl::FormatDuration(retry), " of retries (", s.error_message(),
          "); is shrinkrl-model-server running there (--model-server)?"));
    }
    rpc::Log("model server at %s: %s unavailable (%s); retrying in %s",
             address_, name, s.error_message(), absl::FormatDuration(wait));
    if (rpc::SleepUnlessStopped(wait)) {
      return absl::CancelledError(absl::StrCat("stopped while retrying ", name,
                                               " at the model server at ",
                                               address_));
    }
  }
}

absl::StatusOr<std::vector<TrajectoryChunk>> RemoteModel::Imagine(
    const ImagineRequest& request) {
  proto::ImagineRequest wire;
  wire.set_env_id(env_id_);
  ToProto(request.policy, wire.mutable_policy());
  wire.set_num_steps(request.num_steps);
  wire.set_horizon(request.horizon);
  wire.set_seed(request.seed);
  wire.set_start_from_newest(request.start_from_newest);
  std::vector<TrajectoryChunk> chunks;
  RETURN_IF_ERROR(
      Call("Imagine", kImagineDeadline, [&](grpc::ClientContext* context) {
        // A retried stream starts over: rollouts are
        // deterministic for a seed and a model version.
        chunks.clear();
        auto reader = stub_->Imagine(context, wire);
        proto::ImaginedChunks message;
        while (reader->Read(&message)) {
          for (const proto::TrajectoryChunk& c : message.chunks()) {
            chunks.push_back(FromProto(c));
          }
        }
        return reader->Finish();
      }));
  return chunks;
}

absl::Status RemoteModel::AddIteration(
    int64_t iteration, const std::vector<TrajectoryChunk>& chunks) {
  proto::AddTransitionsRequest request;
  request.set_iteration(iteration);
  for (const TrajectoryChunk& c : chunks) ToProto(c, request.add_chunks());
  return Call("AddTransitions", kTrainingDeadline,
              [&](grpc::ClientContext* context) {
                proto::AddTransitionsReply reply;
                return stub_->AddTransitions(context, request, &reply);
              });
}

absl::StatusOr<ModelServerStatus> RemoteModel::Status() {
  proto::ModelStatus reply;
  RETURN_IF_ERROR(
      Call("Status", kShortDeadline, [&](grpc::ClientContext* context) {
        return stub_->Status(context, proto::ModelStatusRequest(), &reply);
      }));
  ModelServerStatus s;
  s.has_model = reply.has_model();
  s.model_version = reply.model_version();
  s.train_loss = reply.train_loss();
  s.val_loss = reply.val_loss();
  s.zero_delta_val_loss = reply.zero_delta_val_loss();
  s.buffer_size = reply.buffer_size();
  s.transitions_added = reply.transitions_added();
  s.training_in_flight = reply.training_in_flight();
  s.last_iteration = reply.last_iteration();
  s.trainings_skipped = reply.trainings_skipped();
  return s;
}

absl::Status RemoteModel::Save(int64_t iteration, proto::Checkpoint* main) {
  proto::SnapshotRequest request;
  request.set_iteration(iteration);
  proto::SnapshotReply reply;
  RETURN_IF_ERROR(
      Call("Snapshot", kTrainingDeadline, [&](grpc::ClientContext* context) {
        return stub_->Snapshot(context, request, &reply);
      }));
  main->mutable_model_server()->set_snapshot_id(reply.id());
  return absl::OkStatus();
}

proto::ModelServerRef ModelServerRefOf(const proto::Checkpoint& main) {
  if (main.has_model_server()) return main.model_server();
  proto::ModelServerRef ref;
  if (main.blobs().contains("no_model_state")) {
    ref.set_not_answering(true);
  } else if (const auto it = main.blobs().find("model_snapshot");
             it != main.blobs().end()) {
    ref.set_snapshot_id(it->second);
  }
  return ref;
}

absl::Status RemoteModel::Restore(const proto::Checkpoint& main) {
  const proto::ModelServerRef ref = ModelServerRefOf(main);
  if (ref.has_not_answering()) {
    rpc::Log(
        "the checkpoint of iteration %d was written while the model server "
        "did not answer: it holds no model state, and the model server at "
        "%s keeps its own",
        main.iteration(), address_);
    return absl::OkStatus();
  }
  if (!ref.has_snapshot_id()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the checkpoint of iteration ", main.iteration(),
        " records no model server snapshot: it was not written by a run "
        "with a model server at --model-server, so there is no model state "
        "to restore at ",
        address_));
  }
  proto::RestoreRequest request;
  request.set_id(ref.snapshot_id());
  return Call("Restore", kTrainingDeadline, [&](grpc::ClientContext* context) {
    proto::RestoreReply reply;
    return stub_->Restore(context, request, &reply);
  });
}

}  // namespace shrinkrl
