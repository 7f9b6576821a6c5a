#include "actor/rpc/actor_client.h"

#include <unistd.h>

#include <algorithm>
#include <deque>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "common/rpc/rpc.h"
#include "common/wire.h"
#include "proto/learner.grpc.pb.h"

namespace shrinkrl {
namespace {

// Long-lived streams carry a deadline too; when it passes the actor simply
// reconnects (no backoff).
constexpr absl::Duration kStreamDeadline = absl::Hours(1);

}  // namespace

// What the reader thread of one connection hands to the stepping loop.
struct ActorClient::Session {
  std::unique_ptr<proto::Learner::Stub> stub;
  grpc::ClientContext subscribe_context;
  absl::Mutex mu;
  absl::CondVar cv;
  std::deque<proto::PolicyUpdate> updates ABSL_GUARDED_BY(mu);
  bool ended ABSL_GUARDED_BY(mu) = false;
  grpc::Status end_status ABSL_GUARDED_BY(mu);
};

ActorClient::ActorClient(std::shared_ptr<const LoadedTask> task,
                         ActorClientOptions options)
    : task_(std::move(task)), options_(std::move(options)) {
  summary_.actor_id = options_.actor_id;
}

ActorRunSummary ActorClient::live_summary() const {
  absl::MutexLock lock(&live_mu_);
  return live_;
}

absl::Status ActorClient::Run() {
  std::shared_ptr<grpc::Channel> channel =
      rpc::MakeChannel(options_.learner, options_.security);
  rpc::Backoff backoff(absl::Milliseconds(200), options_.max_backoff);
  absl::Time unreachable_since = absl::Now();
  while (!rpc::StopRequested()) {
    Session session;
    session.stub = proto::Learner::NewStub(channel);
    const int connections = summary_.connections;
    const absl::Status status = RunSession(session);
    if (finished_) {
      rpc::Log("the learner finished the run; %lld steps in %lld chunks",
               static_cast<long long>(summary_.steps),
               static_cast<long long>(summary_.chunks_sent));
      return absl::OkStatus();
    }
    if (rpc::StopRequested()) break;
    if (absl::IsInvalidArgument(status) || absl::IsAlreadyExists(status)) {
      return status;  // Refused: retrying would not help.
    }
    if (summary_.connections > connections) {
      backoff.Reset();
      unreachable_since = absl::Now();
    }
    if (absl::IsDeadlineExceeded(status)) continue;
    if (options_.give_up_after > absl::ZeroDuration() &&
        absl::Now() - unreachable_since > options_.give_up_after) {
      return absl::UnavailableError(
          absl::StrCat("--learner ", options_.learner, ": unreachable for ",
                       absl::FormatDuration(absl::Now() - unreachable_since),
                       " (", status.message(), ")"));
    }
    const absl::Duration wait = backoff.Next();
    rpc::Log("learner at %s: %s; retrying in %s (attempt %d)", options_.learner,
             status.message(), absl::FormatDuration(wait), backoff.attempts());
    // Wait for the channel rather than sleep: a learner that comes back
    // is used at once, not after the rest of the backoff.
    const absl::Time until = absl::Now() + wait;
    while (!rpc::StopRequested() && absl::Now() < until) {
      const absl::Duration slice =
          std::min(until - absl::Now(), absl::Milliseconds(200));
      if (channel->WaitForConnected(rpc::Deadline(slice))) break;
    }
  }
  rpc::Log("stopping; %lld steps in %lld chunks",
           static_cast<long long>(summary_.steps),
           static_cast<long long>(summary_.chunks_sent));
  return absl::OkStatus();
}

absl::Status ActorClient::TakeUpdates(Session& session) {
  absl::MutexLock lock(&session.mu);
  if (session.updates.empty() && !session.ended &&
      (quota_.owed() == 0 || core_ == nullptr)) {
    session.cv.WaitWithTimeout(&session.mu, absl::Milliseconds(100));
  }
  absl::Status result;
  while (!session.updates.empty()) {
    const proto::PolicyUpdate u = std::move(session.updates.front());
    session.updates.pop_front();
    if (u.finished()) {
      finished_ = true;
      break;
    }
    if (core_ == nullptr) {
      summary_.actor_id = u.actor_id();
      core_ = std::make_unique<ActorCore>(
          task_, ActorOptions{.actor_id = u.actor_id(),
                              .num_envs = options_.num_envs,
                              .seed = options_.seed,
                              .reset_noise_scale = options_.reset_noise_scale,
                              .chunk_length = options_.chunk_length});
      rpc::SetLogName(absl::StrCat("actor-", u.actor_id()));
    }
    if (quota_.Apply(u.run_id(), u.policy().version(), u.grant_steps())) {
      if (absl::Status s = core_->SetPolicy(FromProto(u.policy())); !s.ok()) {
        result = absl::InvalidArgumentError(absl::StrCat(
            "the learner's policy does not fit this actor: ", s.message()));
        break;
      }
    }
  }
  summary_.policy_version = quota_.version();
  {
    absl::MutexLock live(&live_mu_);
    live_ = summary_;
  }
  if (session.ended && session.updates.empty() && result.ok()) {
    result = rpc::FromGrpc(session.end_status);
    if (result.ok() && !finished_) {
      result = absl::UnavailableError("the learner ended the stream");
    }
  }
  return result;
}

absl::Status ActorClient::PushRound(
    grpc::ClientWriter<proto::PushRequest>& writer) {
  const int per_env =
      quota_.NextRoundPerEnv(options_.num_envs, options_.chunk_length);
  if (per_env == 0) return absl::OkStatus();
  const std::vector<TrajectoryChunk> chunks = core_->Collect(per_env);
  const int64_t steps = int64_t{per_env} * options_.num_envs;
  summary_.steps += steps;
  quota_.Collected(steps);
  proto::PushRequest message;
  for (const TrajectoryChunk& c : chunks) {
    ToProto(c, message.mutable_chunk());
    if (!writer.Write(message)) {
      return absl::UnavailableError("the push stream closed");
    }
    ++summary_.chunks_sent;
  }
  return absl::OkStatus();
}

absl::Status ActorClient::RunSession(Session& session) {
  const TaskSpec& spec = task_->spec();
  quota_.NewSession();
  proto::SubscribeRequest request;
  request.set_actor_id(summary_.actor_id);
  request.set_env_id(spec.id);
  request.set_spec_hash(task_->spec_hash());
  char host[256] = {};
  gethostname(host, sizeof(host) - 1);
  request.set_description(absl::StrCat(host, " pid ", getpid()));
  session.subscribe_context.set_deadline(rpc::Deadline(kStreamDeadline));
  std::unique_ptr<grpc::ClientReader<proto::PolicyUpdate>> reader =
      session.stub->Subscribe(&session.subscribe_context, request);
  std::thread reading([&session, &reader] {
    proto::PolicyUpdate update;
    while (reader->Read(&update)) {
      absl::MutexLock lock(&session.mu);
      session.updates.push_back(update);
      session.cv.SignalAll();
    }
    const grpc::Status status = reader->Finish();
    absl::MutexLock lock(&session.mu);
    session.ended = true;
    session.end_status = status;
    session.cv.SignalAll();
  });

  grpc::ClientContext push_context;
  push_context.set_deadline(rpc::Deadline(kStreamDeadline));
  proto::PushSummary push_summary;
  std::unique_ptr<grpc::ClientWriter<proto::PushRequest>> writer;
  absl::Status result;
  bool counted = false;
  while (!rpc::StopRequested() && result.ok()) {
    result = TakeUpdates(session);
    if (finished_ || !result.ok()) break;
    // Nothing is pushed before this session's first version: the push
    // stream's header carries the run id, and the one of an earlier session
    // (a learner since restarted) would make every chunk stale.
    if (core_ == nullptr || quota_.version() < 0) continue;
    if (!counted) {
      ++summary_.connections;
      counted = true;
      rpc::Log("connected to the learner at %s (run %s, version %lld)",
               options_.learner, quota_.run_id(),
               static_cast<long long>(quota_.version()));
    }
    if (writer == nullptr) {
      writer = session.stub->PushTrajectories(&push_context, &push_summary);
      proto::PushRequest header;
      header.mutable_header()->set_actor_id(summary_.actor_id);
      header.mutable_header()->set_env_id(spec.id);
      header.mutable_header()->set_spec_hash(task_->spec_hash());
      header.mutable_header()->set_run_id(quota_.run_id());
      if (!writer->Write(header)) {
        result = absl::UnavailableError("the push stream closed");
        break;
      }
    }
    result = PushRound(*writer);
  }
  session.subscribe_context.TryCancel();
  if (writer != nullptr) {
    writer->WritesDone();
    const grpc::Status push_status = writer->Finish();
    // A rejected chunk explains the end better than the cancelled stream.
    if (push_status.error_code() == grpc::StatusCode::INVALID_ARGUMENT ||
        push_status.error_code() == grpc::StatusCode::FAILED_PRECONDITION) {
      result = rpc::FromGrpc(push_status);
    }
  }
  reading.join();
  if (result.ok() && !finished_ && !rpc::StopRequested()) {
    result = absl::UnavailableError("disconnected");
  }
  return result;
}

}  // namespace shrinkrl
