#include "learner/rpc/learner_service.h"

#include <optional>
#include <utility>

#include "absl/time/clock.h"
#include "common/rpc/rpc.h"
#include "common/rpc/tsan.h"
#include "common/status_macros.h"
#include "learner/rpc/update_queue.h"

namespace shrinkrl {

// One actor's Subscribe stream: updates are written one at a time, those
// that wait folded into one (update_queue.h). Deleted by gRPC's OnDone,
// after it left the service's map.
class LearnerService::Subscriber final
    : public grpc::ServerWriteReactor<proto::PolicyUpdate> {
 public:
  Subscriber(LearnerService* service, const proto::SubscribeRequest& request)
      : service_(service) {
    if (absl::Status s = service_->AddSubscriber(this, request); !s.ok()) {
      Close(service_->Refused(rpc::ToGrpc(s)));
    }
  }

  // Queues an update; one that says the run is finished ends the stream
  // (OK) once it is written.
  void Send(proto::PolicyUpdate update) {
    absl::MutexLock lock(&mu_);
    if (closed_) return;
    close_after_ = close_after_ || update.finished();
    queue_.Push(std::move(update));
    WriteNextLocked();
  }

  void Close(const grpc::Status& status) {
    absl::MutexLock lock(&mu_);
    CloseLocked(status);
  }

  void OnWriteDone(bool ok) override {
    rpc::TakeBack(this);
    absl::MutexLock lock(&mu_);
    queue_.WriteDone();
    if (!ok) return CloseLocked(grpc::Status::CANCELLED);
    if (pending_close_) return CloseLocked(*pending_close_);
    if (queue_.waiting()) return WriteNextLocked();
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
  // Starts the next write unless one is in flight.
  void WriteNextLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    const proto::PolicyUpdate* next = queue_.StartWrite();
    if (next == nullptr) return;
    rpc::HandOver(this);
    StartWrite(next);
  }
  void CloseLocked(const grpc::Status& status)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (closed_) return;
    if (queue_.writing()) {  // Finish waits for the write in flight.
      pending_close_ = status;
      return;
    }
    closed_ = true;
    rpc::HandOver(this);
    Finish(status);
  }

  LearnerService* const service_;
  absl::Mutex mu_;
  UpdateQueue queue_ ABSL_GUARDED_BY(mu_);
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
      book_(task_, options_) {}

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
  {
    absl::MutexLock lock(&mu_);
    c = book_.counters();
  }
  c.status.set_refused_calls(refused_calls_.load());
  return c;
}

absl::Status LearnerService::AddSubscriber(Subscriber* s,
                                           const proto::SubscribeRequest& r) {
  absl::MutexLock lock(&mu_);
  ASSIGN_OR_RETURN(const int id, book_.Subscribe(r));
  subscribers_[s] = id;
  cv_.SignalAll();
  rpc::Log("actor %d subscribed (%s); %d connected", id,
           rpc::PeerText(r.description()),
           static_cast<int>(subscribers_.size()));
  if (std::optional<proto::PolicyUpdate> first = book_.FirstUpdate(id)) {
    s->Send(*std::move(first));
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
  book_.Unsubscribe(id);
  cv_.SignalAll();
}

void LearnerService::SendLocked(
    const std::vector<proto::PolicyUpdate>& updates) {
  for (const proto::PolicyUpdate& u : updates) {
    for (const auto& [s, id] : subscribers_) {
      if (id == u.actor_id()) s->Send(u);
    }
  }
}

absl::StatusOr<int64_t> LearnerService::BindPush(
    const proto::StreamHeader& header) {
  absl::MutexLock lock(&mu_);
  return book_.BindPush(header);
}

void LearnerService::ReleasePush(int64_t subscription) {
  absl::MutexLock lock(&mu_);
  book_.ReleasePush(subscription);
}

absl::StatusOr<bool> LearnerService::Offer(const proto::StreamHeader& header,
                                           int64_t subscription,
                                           const proto::TrajectoryChunk& wire) {
  absl::StatusOr<TrajectoryChunk> checked = CheckChunk(*task_, header, wire);
  absl::MutexLock lock(&mu_);
  absl::StatusOr<bool> admitted =
      book_.Offer(header, subscription, std::move(checked));
  if (admitted.ok() && *admitted) cv_.SignalAll();
  return admitted;
}

absl::StatusOr<CollectedBatch> LearnerService::Collect(
    const PolicySnapshot& snapshot) {
  absl::MutexLock lock(&mu_);
  book_.Open(snapshot);
  absl::Time said = absl::Now();
  while (!book_.StartGranting()) {
    if (rpc::StopRequested()) return absl::CancelledError("stop requested");
    if (absl::Now() - said > absl::Seconds(10)) {
      rpc::Log("waiting for actors: %d of %d connected", book_.actors(),
               options_.min_actors);
      said = absl::Now();
    }
    cv_.WaitWithTimeout(&mu_, absl::Milliseconds(100));
  }
  SendLocked(book_.PolicyForAll());
  SendLocked(book_.Rebalance());
  while (!book_.Complete()) {
    if (rpc::StopRequested()) return absl::CancelledError("stop requested");
    cv_.WaitWithTimeout(&mu_, absl::Milliseconds(100));
    book_.RevokeSilentGrants();
    SendLocked(book_.Rebalance());
    book_.LogSilentActors();
  }
  return book_.Close(snapshot.version);
}

void LearnerService::Finish() {
  absl::MutexLock lock(&mu_);
  SendLocked(book_.Finish());
  const absl::Time until = absl::Now() + absl::Seconds(5);
  while (!subscribers_.empty() && absl::Now() < until) {
    cv_.WaitWithTimeout(&mu_, absl::Milliseconds(50));
  }
}

std::string LearnerService::Summary() const {
  absl::MutexLock lock(&mu_);
  return book_.Summary();
}

void LearnerService::Stop() {
  absl::MutexLock lock(&mu_);
  for (const auto& [s, id] : subscribers_) {
    s->Close(grpc::Status(grpc::StatusCode::UNAVAILABLE,
                          "the learner is shutting down"));
  }
}

}  // namespace shrinkrl
