#include "learner/rpc/batch_book.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/rpc/rpc.h"
#include "common/status_macros.h"
#include "common/wire.h"

namespace shrinkrl {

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

BatchBook::BatchBook(std::shared_ptr<const LoadedTask> task,
                     const LearnerServiceOptions& options)
    : task_(std::move(task)),
      options_(options),
      max_open_steps_(options_.max_open_steps > 0
                          ? options_.max_open_steps
                          : 4 * int64_t{options_.batch_steps} +
                                kMaxChunkSteps) {}

absl::StatusOr<int> BatchBook::Subscribe(const proto::SubscribeRequest& r) {
  const TaskSpec& spec = task_->spec();
  if (r.env_id() != spec.id || r.spec_hash() != task_->spec_hash()) {
    return absl::InvalidArgumentError(
        absl::StrCat("Subscribe: this learner trains '", spec.id,
                     "' (spec hash ", task_->spec_hash(), "); the actor runs '",
                     rpc::PeerText(r.env_id()), "' (", r.spec_hash(),
                     "): give both the same --env or task file, and build"));
  }
  int id = r.actor_id();
  if (id < 0) {
    id = 0;
    while (known_ids_.contains(id)) ++id;
  }
  if (subscription_of_.contains(id)) {
    return absl::AlreadyExistsError(absl::StrCat(
        "Subscribe: actor id ", id,
        " is already subscribed; give each actor its own --actor-id"));
  }
  known_ids_.insert(id);
  subscription_of_[id] = ++last_subscription_;
  last_chunk_[id] = absl::Now();
  return id;
}

std::optional<proto::PolicyUpdate> BatchBook::FirstUpdate(int actor_id) const {
  if (finished_) return MakeUpdate(actor_id, 0);
  if (!published_) return std::nullopt;
  const bool unbounded = options_.max_policy_lag > 0 && granting_;
  return MakeUpdate(actor_id, unbounded ? -1 : 0);
}

void BatchBook::Unsubscribe(int actor_id) {
  if (subscription_of_.erase(actor_id) == 0) return;
  barred_.erase(actor_id);
  // Its grant dies with its stream: nothing is owed by a stream that no
  // longer exists, so the steps it lacked are granted afresh (to the others,
  // or to the actor itself when it subscribes again, even with the same id).
  if (auto g = grants_.find(actor_id); g != grants_.end()) {
    g->second.granted = g->second.received;
  }
}

absl::StatusOr<int64_t> BatchBook::BindPush(const proto::StreamHeader& header) {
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

void BatchBook::ReleasePush(int64_t subscription) {
  pushing_.erase(subscription);
}

absl::StatusOr<bool> BatchBook::Offer(const proto::StreamHeader& header,
                                      int64_t subscription,
                                      absl::StatusOr<TrajectoryChunk> checked) {
  absl::Status valid = checked.status();
  const int64_t version = published_ ? policy_.version() : -1;
  if (valid.ok() &&
      (checked->policy_version > version || checked->policy_version < 0)) {
    valid = absl::InvalidArgumentError(
        absl::StrCat("chunk policy_version ", checked->policy_version,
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
  TrajectoryChunk chunk = *std::move(checked);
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
  // It pushes again, so it may be granted again; this chunk no grant covers.
  const bool barred = barred_.erase(chunk.actor_id) > 0;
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
  // Its grant was taken back and no new one covers the chunk: the steps
  // were granted to others, so it would only lengthen the batch.
  if (auto g = grants_.find(chunk.actor_id);
      chunk.policy_version == version &&
      (barred || (g != grants_.end() && g->second.revoked &&
                  g->second.received >= g->second.granted))) {
    CountStale("grant_revoked", chunk.length());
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
  return true;
}

void BatchBook::CountStale(const char* reason, int64_t steps) {
  ++stale_by_reason_[reason];
  ++stale_chunks_;
  stale_steps_ += steps;
  stale_since_batch_ += steps;
}

proto::PolicyUpdate BatchBook::MakeUpdate(int actor_id, int64_t grant) const {
  proto::PolicyUpdate u;
  u.set_run_id(options_.run_id);
  u.set_actor_id(actor_id);
  *u.mutable_policy() = policy_;
  u.set_grant_steps(grant);
  u.set_finished(finished_);
  return u;
}

void BatchBook::Open(const PolicySnapshot& snapshot) {
  ToProto(snapshot, &policy_);
  published_ = true;
  collecting_ = true;
  grants_.clear();
  said_silent_.clear();
  said_waiting_ = false;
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
}

bool BatchBook::StartGranting() {
  granting_ = granting_ || actors() >= options_.min_actors;
  return granting_;
}

std::vector<proto::PolicyUpdate> BatchBook::PolicyForAll() const {
  std::vector<proto::PolicyUpdate> updates;
  for (const auto& [id, serial] : subscription_of_) {
    updates.push_back(MakeUpdate(id, options_.max_policy_lag > 0 ? -1 : 0));
  }
  return updates;
}

int64_t BatchBook::Outstanding() const {
  int64_t outstanding = 0;
  for (const auto& [id, serial] : subscription_of_) {
    auto it = grants_.find(id);
    if (it != grants_.end()) {
      outstanding +=
          std::max<int64_t>(0, it->second.granted - it->second.received);
    }
  }
  return outstanding;
}

int64_t BatchBook::Grantees() const {
  int64_t n = 0;
  for (const auto& [id, serial] : subscription_of_) n += !barred_.contains(id);
  return n;
}

std::vector<proto::PolicyUpdate> BatchBook::Rebalance() {
  std::vector<proto::PolicyUpdate> updates;
  const int64_t n = Grantees();
  if (!granting_ || options_.max_policy_lag > 0 || n == 0) return updates;
  const int64_t deficit = options_.batch_steps - open_steps_ - Outstanding();
  if (deficit <= 0) return updates;
  const int64_t each = (deficit + n - 1) / n;
  const absl::Time now = absl::Now();
  for (const auto& [id, serial] : subscription_of_) {
    if (barred_.contains(id)) continue;
    Grant& grant = grants_[id];
    grant.granted += each;
    grant.since = now;
    updates.push_back(MakeUpdate(id, each));
  }
  return updates;
}

void BatchBook::RevokeSilentGrants(absl::Time now) {
  if (options_.max_policy_lag > 0 || !collecting_ ||
      options_.grant_timeout <= absl::ZeroDuration()) {
    return;
  }
  for (const auto& [id, serial] : subscription_of_) {
    auto it = grants_.find(id);
    if (it == grants_.end() || it->second.received >= it->second.granted) {
      continue;
    }
    Grant& grant = it->second;
    const absl::Duration silent = now - std::max(grant.since, last_chunk_[id]);
    if (silent < options_.grant_timeout) continue;
    if (Grantees() <= 1) {  // It is the only one that may be granted.
      if (!said_waiting_) {
        rpc::Log(
            "actor %d owes %d steps and sent nothing for %.1f s; no "
            "other actor is connected to take them: waiting",
            id, grant.granted - grant.received, absl::ToDoubleSeconds(silent));
        said_waiting_ = true;
      }
      continue;
    }
    rpc::Log(
        "took back actor %d's grant of %d steps: it sent nothing for "
        "%.1f s",
        id, grant.granted - grant.received, absl::ToDoubleSeconds(silent));
    grant.granted = grant.received;
    grant.revoked = true;
    barred_.insert(id);
    ++revoked_grants_;
  }
}

bool BatchBook::Complete() const {
  if (open_steps_ < options_.batch_steps) return false;
  return options_.max_policy_lag > 0 || Outstanding() == 0;
}

void BatchBook::LogSilentActors() {
  const absl::Time now = absl::Now();
  for (const auto& [id, serial] : subscription_of_) {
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

CollectedBatch BatchBook::Close(int64_t version) {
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
  std::map<int, int64_t> by_actor;
  for (const TrajectoryChunk& c : batch.chunks) {
    const int lag = static_cast<int>(version - c.policy_version);
    lag_sum += static_cast<double>(lag) * c.length();
    batch.max_lag = std::max(batch.max_lag, lag);
    steps += c.length();
    by_actor[c.actor_id] += c.length();
  }
  for (const auto& [id, n] : by_actor) steps_by_actor_[id] += n;
  batch.mean_lag = steps > 0 ? lag_sum / steps : 0.0;
  if (absl::Now() - last_batch_log_ > absl::Seconds(10)) {
    std::string split;
    for (const auto& [id, n] : by_actor)
      absl::StrAppend(&split, " ", id, "=", n);
    rpc::Log("batch of version %d: %d steps from actors%s", version, steps,
             split);
    last_batch_log_ = absl::Now();
  }
  batch.stale_steps = stale_since_batch_;
  stale_since_batch_ = 0;
  ++iterations_;
  env_steps_ += steps;
  return batch;
}

std::vector<proto::PolicyUpdate> BatchBook::Finish() {
  finished_ = true;
  std::vector<proto::PolicyUpdate> updates;
  for (const auto& [id, serial] : subscription_of_) {
    updates.push_back(MakeUpdate(id, 0));
  }
  return updates;
}

BatchBook::Counters BatchBook::counters() const {
  Counters c;
  c.rejected_by_reason = rejected_by_reason_;
  c.stale_by_reason = stale_by_reason_;
  proto::LearnerStatus* r = &c.status;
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
  r->set_actors(actors());
  r->set_revoked_grants(revoked_grants_);
  for (const auto& [id, steps] : steps_by_actor_) {
    (*r->mutable_steps_by_actor())[id] = steps;
  }
  r->set_finished(finished_);
  return c;
}

std::string BatchBook::Summary() const {
  std::string text = absl::StrCat("chunks accepted ", accepted_, " rejected ",
                                  rejected_, " stale ", stale_chunks_, " (",
                                  stale_steps_, " steps); steps by actor");
  for (const auto& [id, steps] : steps_by_actor_) {
    absl::StrAppend(&text, " ", id, "=", steps);
  }
  return text;
}

}  // namespace shrinkrl
