#include "learner/rpc/learner_service.h"

#include <algorithm>
#include <deque>
#include <optional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/rpc/rpc.h"
#include "common/rpc/tsan.h"
#include "common/status_macros.h"
#include "common/wire.h"

namespace shrinkrl {

// One actor's Subscribe stream: updates are queued and written one at a
// time. Deleted by gRPC's OnDone, after it left the service's map.
class LearnerService::Subscriber final
    : public grpc::ServerWriteReactor<proto::PolicyUpdate> {
 public:
  Subscriber(LearnerService* service, const proto::SubscribeRequest& request)
      : service_(service) {
    if (absl::Status s = service_->AddSubscriber(this, request); !s.ok()) {
      Close(service_->Refused(rpc::ToGrpc(s)));
    }
  }

  // Queues an update; `last` ends the stream (OK) once it is written.
  void Send(proto::PolicyUpdate update, bool last = false) {
    absl::MutexLock lock(&mu_);
    if (closed_) return;
    queue_.push_back(std::move(update));
    close_after_ = close_after_ || last;
    if (!writing_) WriteNextLocked();
  }

  void Close(const grpc::Status& status) {
    absl::MutexLock lock(&mu_);
    CloseLocked(status);
  }

  void OnWriteDone(bool ok) override {
    rpc::TakeBack(this);
    absl::MutexLock lock(&mu_);
    writing_ = false;
    queue_.pop_front();
    if (!ok) return CloseLocked(grpc::Status::CANCELLED);
    if (pending_close_) return CloseLocked(*pending_close_);
    if (!queue_.empty()) return WriteNextLocked();
    if (close_after_) CloseLocked(grpc::Status::OK);
  }

  void OnCancel() override {
    Close(grpc::Status::CANCELLED);
    rpc::HandOver(this);  // Before OnDone.
  }

  void OnDone() override {
    rpc::TakeBack(this);
    service_->RemoveSubscriber(this);
    delete this;
  }

 private:
  void WriteNextLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    writing_ = true;
    rpc::HandOver(this);
    StartWrite(&queue_.front());
  }
  void CloseLocked(const grpc::Status& status)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (closed_) return;
    if (writing_) {  // Finish waits for the write in flight.
      pending_close_ = status;
      return;
    }
    closed_ = true;
    rpc::HandOver(this);
    Finish(status);
  }

  LearnerService* const service_;
  absl::Mutex mu_;
  std::deque<proto::PolicyUpdate> queue_ ABSL_GUARDED_BY(mu_);
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool close_after_ ABSL_GUARDED_BY(mu_) = false;
  bool closed_ ABSL_GUARDED_BY(mu_) = false;
  std::optional<grpc::Status> pending_close_ ABSL_GUARDED_BY(mu_);
};

// One actor's PushTrajectories stream: a header, then chunks. Bound to its
// actor's subscription from the header on (BindPush), until it ends.
class LearnerService::Pusher final
    : public grpc::ServerReadReactor<proto::PushRequest> {
 public:
  Pusher(LearnerService* service, proto::PushSummary* summary)
      : service_(service), summary_(summary) {
    rpc::HandOver(this);
    StartRead(&request_);
  }

  void OnReadDone(bool ok) override {
    rpc::TakeBack(this);
    if (!ok) return End(grpc::Status::OK);  // The actor half-closed.
    if (!header_) {
      if (!request_.has_header()) {
        return Refuse(grpc::Status(
            grpc::StatusCode::FAILED_PRECONDITION,
            "PushTrajectories: the first message must be a StreamHeader"));
      }
      if (absl::Status s =
              CheckStreamHeader(*service_->task_, request_.header());
          !s.ok()) {
        return Refuse(rpc::ToGrpc(s));
      }
      absl::StatusOr<int64_t> bound = service_->BindPush(request_.header());
      if (!bound.ok()) return Refuse(rpc::ToGrpc(bound.status()));
      subscription_ = *bound;
      header_ = request_.header();
    } else if (!request_.has_chunk()) {
      return Refuse(grpc::Status(
          grpc::StatusCode::INVALID_ARGUMENT,
          "PushTrajectories: a second StreamHeader; send only chunks after "
          "the first"));
    } else {
      const absl::StatusOr<bool> admitted =
          service_->Offer(*header_, subscription_, request_.chunk());
      if (!admitted.ok()) return End(rpc::ToGrpc(admitted.status()));
      if (*admitted) {
        summary_->set_accepted_chunks(summary_->accepted_chunks() + 1);
      } else {
        summary_->set_stale_chunks(summary_->stale_chunks() + 1);
      }
    }
    rpc::HandOver(this);
    StartRead(&request_);
  }

  void OnDone() override {
    rpc::TakeBack(this);
    delete this;
  }

 private:
  // Before Finish, so that the actor's next stream, opened once this one's
  // status reached it, finds its subscription free.
  void End(const grpc::Status& status) {
    if (header_) service_->ReleasePush(subscription_);
    rpc::HandOver(this);
    Finish(status);
  }
  // Ends the stream for what it sent besides chunks (counted).
  void Refuse(const grpc::Status& status) { End(service_->Refused(status)); }

  LearnerService* const service_;
  proto::PushSummary* const summary_;
  proto::PushRequest request_;
  std::optional<proto::StreamHeader> header_;
  int64_t subscription_ = 0;  // Set with header_.
};

LearnerService::LearnerService(std::shared_ptr<const LoadedTask> task,
                               LearnerServiceOptions options)
    : task_(std::move(task)),
      options_(std::move(options)),
      max_open_steps_(options_.max_open_steps > 0
                          ? options_.max_open_steps
                          : 4 * int64_t{options_.batch_steps} +
                                kMaxChunkSteps) {}

LearnerService::~LearnerService() { Stop(); }

grpc::ServerWriteReactor<proto::PolicyUpdate>* LearnerService::Subscribe(
    grpc::CallbackServerContext* context,
    const proto::SubscribeRequest* request) {
  if (grpc::Status s = rpc::Authorize(*context, options_.auth_token); !s.ok()) {
    return rpc::RefusedWriter<proto::PolicyUpdate>(Refused(s));
  }
  return new Subscriber(this, *request);
}

grpc::ServerReadReactor<proto::PushRequest>* LearnerService::PushTrajectories(
    grpc::CallbackServerContext* context, proto::PushSummary* summary) {
  if (grpc::Status s = rpc::Authorize(*context, options_.auth_token); !s.ok()) {
    return rpc::RefusedReader<proto::PushRequest>(Refused(s));
  }
  return new Pusher(this, summary);
}

grpc::ServerUnaryReactor* LearnerService::Status(
    grpc::CallbackServerContext* context, const proto::LearnerStatusRequest*,
    proto::LearnerStatus* r) {
  if (grpc::Status s = rpc::Authorize(*context, options_.auth_token); !s.ok()) {
    return rpc::RefusedUnary(context, Refused(s));
  }
  *r = counters().status;
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

LearnerService::Counters LearnerService::counters() const {
  Counters c;
  proto::LearnerStatus* r = &c.status;
  {
    absl::MutexLock lock(&mu_);
    c.rejected_by_reason = rejected_by_reason_;
    c.stale_by_reason = stale_by_reason_;
    r->set_run_id(options_.run_id);
    r->set_env_id(task_->spec().id);
    r->set_version(published_ ? policy_.version() : -1);
    r->set_iteration(iterations_);
    r->set_env_steps(env_steps_);
    r->set_batch_steps(open_steps_);
    r->set_accepted_chunks(accepted_);
    r->set_rejected_chunks(rejected_);
    r->set_stale_chunks(stale_chunks_);
    r->set_stale_steps(stale_steps_);
    r->set_actors(static_cast<int>(subscribers_.size()));
    for (const auto& [id, steps] : steps_by_actor_) {
      (*r->mutable_steps_by_actor())[id] = steps;
    }
    r->set_finished(finished_);
  }
  r->set_refused_calls(refused_calls_.load());
  return c;
}

absl::Status LearnerService::AddSubscriber(Subscriber* s,
                                           const proto::SubscribeRequest& r) {
  const TaskSpec& spec = task_->spec();
  if (r.env_id() != spec.id || r.spec_hash() != task_->spec_hash()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "Subscribe: this learner trains '", spec.id, "' (spec hash ",
        task_->spec_hash(), "); the actor runs '", rpc::PeerText(r.env_id()),
        "' (", r.spec_hash(), "): give both the same --env and build"));
  }
  absl::MutexLock lock(&mu_);
  int id = r.actor_id();
  if (id < 0) {
    id = 0;
    while (known_ids_.contains(id)) ++id;
  }
  for (const auto& [other, other_id] : subscribers_) {
    if (other_id == id) {
      return absl::AlreadyExistsError(absl::StrCat(
          "Subscribe: actor id ", id,
          " is already subscribed; give each actor its own --actor-id"));
    }
  }
  known_ids_.insert(id);
  subscribers_[s] = id;
  subscription_of_[id] = ++last_subscription_;
  last_chunk_[id] = absl::Now();
  cv_.SignalAll();
  rpc::Log("actor %d subscribed (%s); %d connected", id,
           rpc::PeerText(r.description()),
           static_cast<int>(subscribers_.size()));
  if (finished_) {
    s->Send(MakeUpdate(id, 0), /*last=*/true);
  } else if (published_) {
    const bool unbounded = options_.max_policy_lag > 0 && granting_;
    s->Send(MakeUpdate(id, unbounded ? -1 : 0));
  }
  return absl::OkStatus();
}

void LearnerService::RemoveSubscriber(Subscriber* s) {
  absl::MutexLock lock(&mu_);
  auto it = subscribers_.find(s);
  if (it == subscribers_.end()) return;
  const int id = it->second;
  rpc::Log("actor %d left; %d connected", id,
           static_cast<int>(subscribers_.size()) - 1);
  subscribers_.erase(it);
  subscription_of_.erase(id);  // Its push stream's chunks are stale now.
  // Its grant dies with its stream: nothing is owed by a stream that no
  // longer exists, so the steps it lacked are granted afresh (to the others,
  // or to the actor itself when it subscribes again, even with the same id).
  if (auto g = grants_.find(id); g != grants_.end()) {
    g->second.granted = g->second.received;
  }
  cv_.SignalAll();
}

absl::StatusOr<int64_t> LearnerService::BindPush(
    const proto::StreamHeader& header) {
  absl::MutexLock lock(&mu_);
  const int id = header.actor_id();
  auto it = subscription_of_.find(id);
  if (it == subscription_of_.end()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "StreamHeader: actor id ", id,
        " is not subscribed; Subscribe first, then push its chunks"));
  }
  if (!pushing_.insert(it->second).second) {
    return absl::AlreadyExistsError(
        absl::StrCat("StreamHeader: actor id ", id,
                     " already has a push stream open; one per subscription"));
  }
  return it->second;
}

void LearnerService::ReleasePush(int64_t subscription) {
  absl::MutexLock lock(&mu_);
  pushing_.erase(subscription);
}

absl::Status CheckStreamHeader(const LoadedTask& task,
                               const proto::StreamHeader& header) {
  const TaskSpec& spec = task.spec();
  if (header.env_id() != spec.id || header.spec_hash() != task.spec_hash()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "StreamHeader: this learner trains '", spec.id, "' (spec hash ",
        task.spec_hash(), "), the stream is for '",
        rpc::PeerText(header.env_id()), "' (", header.spec_hash(), ")"));
  }
  if (header.actor_id() < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("StreamHeader: actor_id ", header.actor_id(),
                     " is not an id (subscribe first to be assigned one)"));
  }
  return absl::OkStatus();
}

absl::StatusOr<TrajectoryChunk> CheckChunk(const LoadedTask& task,
                                           const proto::StreamHeader& header,
                                           const proto::TrajectoryChunk& wire) {
  const TaskSpec& spec = task.spec();
  TrajectoryChunk chunk = FromProto(wire);
  RETURN_IF_ERROR(ValidateChunk(chunk, spec.model_state_dim(), spec.act_dim));
  if (chunk.env_id != spec.id) {
    return absl::InvalidArgumentError(
        absl::StrCat("chunk env_id '", rpc::PeerText(chunk.env_id),
                     "', expected '", spec.id, "'"));
  }
  if (chunk.length() > kMaxChunkSteps) {
    return absl::InvalidArgumentError(absl::StrCat(
        "chunk of ", chunk.length(), " steps; at most ", kMaxChunkSteps));
  }
  if (chunk.actor_id != header.actor_id()) {
    return absl::InvalidArgumentError(
        absl::StrCat("chunk actor_id ", chunk.actor_id,
                     " differs from the stream header's ", header.actor_id()));
  }
  return chunk;
}

absl::StatusOr<bool> LearnerService::Offer(const proto::StreamHeader& header,
                                           int64_t subscription,
                                           const proto::TrajectoryChunk& wire) {
  absl::StatusOr<TrajectoryChunk> checked = CheckChunk(*task_, header, wire);
  absl::Status valid = checked.status();
  TrajectoryChunk chunk = valid.ok() ? *std::move(checked) : TrajectoryChunk();
  absl::MutexLock lock(&mu_);
  const int64_t version = published_ ? policy_.version() : -1;
  if (valid.ok() && chunk.policy_version > version) {
    valid = absl::InvalidArgumentError(
        absl::StrCat("chunk policy_version ", chunk.policy_version,
                     " was never published (the newest is ", version, ")"));
  }
  if (!valid.ok()) {
    ++rejected_;
    ++rejected_by_reason_["invalid"];
    if (said_rejected_.insert(header.actor_id()).second) {
      rpc::Log("rejected a chunk of actor %d: %s", header.actor_id(),
               valid.message());
    }
    return absl::InvalidArgumentError(
        absl::StrCat("rejected chunk: ", valid.message()));
  }
  // The subscription this stream belongs to has ended: its grant was
  // handed on, so the chunk is dropped (counted once) and the stream ends.
  if (auto it = subscription_of_.find(chunk.actor_id);
      it == subscription_of_.end() || it->second != subscription) {
    CountStale("unsubscribed", chunk.length());
    return absl::FailedPreconditionError(absl::StrCat(
        "the subscription of actor ", chunk.actor_id,
        " this push stream belongs to has ended; subscribe again"));
  }
  last_chunk_[chunk.actor_id] = absl::Now();
  // A stream from before a learner restart, a version the batch does not
  // admit, or (no lag) a chunk of a version whose batch has closed:
  // counted once, as stale, and dropped.
  if (header.run_id() != options_.run_id ||
      chunk.policy_version < version - options_.max_policy_lag ||
      (options_.max_policy_lag == 0 && !collecting_)) {
    CountStale(header.run_id() != options_.run_id ? "restarted"
               : chunk.policy_version < version - options_.max_policy_lag
                   ? "too_old"
                   : "batch_closed",
               chunk.length());
    return false;
  }
  if (open_steps_ + chunk.length() > max_open_steps_) {
    ++rejected_;
    ++rejected_by_reason_["batch_full"];
    if (said_rejected_.insert(header.actor_id()).second) {
      rpc::Log("refused a chunk of actor %d: the open batch is full (%d steps)",
               header.actor_id(), open_steps_);
    }
    return absl::ResourceExhaustedError(absl::StrCat(
        "the open batch already holds ", open_steps_, " steps; a chunk of ",
        chunk.length(), " would pass its bound of ", max_open_steps_,
        " steps; send again later"));
  }
  ++accepted_;
  if (chunk.policy_version == version) {
    grants_[chunk.actor_id].received += chunk.length();
  }
  open_steps_ += chunk.length();
  open_.push_back(std::move(chunk));
  cv_.SignalAll();
  return true;
}

void LearnerService::CountStale(const char* reason, int64_t steps) {
  ++stale_by_reason_[reason];
  ++stale_chunks_;
  stale_steps_ += steps;
  stale_since_batch_ += steps;
}

proto::PolicyUpdate LearnerService::MakeUpdate(int actor_id,
                                               int64_t grant) const {
  proto::PolicyUpdate u;
  u.set_run_id(options_.run_id);
  u.set_actor_id(actor_id);
  *u.mutable_policy() = policy_;
  u.set_grant_steps(grant);
  u.set_finished(finished_);
  return u;
}

int64_t LearnerService::Outstanding() const {
  int64_t outstanding = 0;
  for (const auto& [s, id] : subscribers_) {
    auto it = grants_.find(id);
    if (it != grants_.end()) {
      outstanding +=
          std::max<int64_t>(0, it->second.granted - it->second.received);
    }
  }
  return outstanding;
}

void LearnerService::Rebalance() {
  if (!granting_ || options_.max_policy_lag > 0 || subscribers_.empty()) return;
  const int64_t deficit = options_.batch_steps - open_steps_ - Outstanding();
  if (deficit <= 0) return;
  const int64_t n = static_cast<int64_t>(subscribers_.size());
  const int64_t each = (deficit + n - 1) / n;
  for (const auto& [s, id] : subscribers_) {
    grants_[id].granted += each;
    s->Send(MakeUpdate(id, each));
  }
}

bool LearnerService::BatchComplete() const {
  if (open_steps_ < options_.batch_steps) return false;
  return options_.max_policy_lag > 0 || Outstanding() == 0;
}

void LearnerService::LogSilentActors() {
  const absl::Time now = absl::Now();
  for (const auto& [s, id] : subscribers_) {
    auto it = grants_.find(id);
    const bool owes =
        options_.max_policy_lag > 0 ||
        (it != grants_.end() && it->second.received < it->second.granted);
    if (owes && now - last_chunk_[id] > options_.silent_after &&
        said_silent_.insert(id).second) {
      rpc::Log("actor %d owes steps but sent nothing for %s", id,
               absl::FormatDuration(now - last_chunk_[id]));
    }
  }
}

absl::StatusOr<CollectedBatch> LearnerService::Collect(
    const PolicySnapshot& snapshot) {
  absl::MutexLock lock(&mu_);
  ToProto(snapshot, &policy_);
  published_ = true;
  collecting_ = true;
  grants_.clear();
  said_silent_.clear();
  // Chunks left from older versions: those the lag still admits stay.
  std::vector<TrajectoryChunk> kept;
  open_steps_ = 0;
  for (TrajectoryChunk& c : open_) {
    if (c.policy_version >= snapshot.version - options_.max_policy_lag) {
      open_steps_ += c.length();
      kept.push_back(std::move(c));
    } else {
      CountStale("superseded", c.length());
    }
  }
  open_ = std::move(kept);
  const bool unbounded = options_.max_policy_lag > 0;
  absl::Time said = absl::Now();
  while (!granting_) {
    if (static_cast<int>(subscribers_.size()) >= options_.min_actors) {
      granting_ = true;
      break;
    }
    if (rpc::StopRequested()) return absl::CancelledError("stop requested");
    if (absl::Now() - said > absl::Seconds(10)) {
      rpc::Log("waiting for actors: %d of %d connected",
               static_cast<int>(subscribers_.size()), options_.min_actors);
      said = absl::Now();
    }
    cv_.WaitWithTimeout(&mu_, absl::Milliseconds(100));
  }
  for (const auto& [s, id] : subscribers_) {
    s->Send(MakeUpdate(id, unbounded ? -1 : 0));
  }
  Rebalance();
  while (!BatchComplete()) {
    if (rpc::StopRequested()) return absl::CancelledError("stop requested");
    cv_.WaitWithTimeout(&mu_, absl::Milliseconds(100));
    Rebalance();
    LogSilentActors();
  }
  collecting_ = false;
  CollectedBatch batch;
  batch.chunks = std::move(open_);
  open_.clear();
  open_steps_ = 0;
  std::stable_sort(batch.chunks.begin(), batch.chunks.end(),
                   [](const TrajectoryChunk& a, const TrajectoryChunk& b) {
                     return a.actor_id < b.actor_id;
                   });
  double lag_sum = 0.0;
  int64_t steps = 0;
  for (const TrajectoryChunk& c : batch.chunks) {
    const int lag = static_cast<int>(snapshot.version - c.policy_version);
    lag_sum += static_cast<double>(lag) * c.length();
    batch.max_lag = std::max(batch.max_lag, lag);
    steps += c.length();
    steps_by_actor_[c.actor_id] += c.length();
  }
  batch.mean_lag = steps > 0 ? lag_sum / steps : 0.0;
  if (absl::Now() - last_batch_log_ > absl::Seconds(10)) {
    std::map<int, int64_t> by_actor;
    for (const TrajectoryChunk& c : batch.chunks) {
      by_actor[c.actor_id] += c.length();
    }
    std::string split;
    for (const auto& [id, n] : by_actor)
      absl::StrAppend(&split, " ", id, "=", n);
    rpc::Log("batch of version %d: %d steps from actors%s", snapshot.version,
             steps, split);
    last_batch_log_ = absl::Now();
  }
  batch.stale_steps = stale_since_batch_;
  stale_since_batch_ = 0;
  ++iterations_;
  env_steps_ += steps;
  return batch;
}

void LearnerService::Finish() {
  absl::MutexLock lock(&mu_);
  finished_ = true;
  for (const auto& [s, id] : subscribers_) {
    s->Send(MakeUpdate(id, 0), /*last=*/true);
  }
  const absl::Time until = absl::Now() + absl::Seconds(5);
  while (!subscribers_.empty() && absl::Now() < until) {
    cv_.WaitWithTimeout(&mu_, absl::Milliseconds(50));
  }
}

std::string LearnerService::Summary() const {
  absl::MutexLock lock(&mu_);
  std::string text = absl::StrCat("chunks accepted ", accepted_, " rejected ",
                                  rejected_, " stale ", stale_chunks_, " (",
                                  stale_steps_, " steps); steps by actor");
  for (const auto& [id, steps] : steps_by_actor_) {
    absl::StrAppend(&text, " ", id, "=", steps);
  }
  return text;
}

void LearnerService::Stop() {
  absl::MutexLock lock(&mu_);
  for (const auto& [s, id] : subscribers_) {
    s->Close(grpc::Status(grpc::StatusCode::UNAVAILABLE,
                          "the learner is shutting down"));
  }
}

}  // namespace shrinkrl
