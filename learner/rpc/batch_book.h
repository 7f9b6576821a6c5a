// What the learner's service keeps between the actors' streams and the
// training loop, without the streams: which actor ids are subscribed (each
// subscription with its own serial), which subscriptions have a push stream
// open, every actor's grant for the published version, the open batch, and
// the counters Status reports. LearnerService (learner_service.h) adds the
// gRPC streams, the waiting and the sending; tests and tests/fuzz drive a
// book directly, one call at a time, as the service's RPCs would.
//
// Flow control (docs/design.md §3–§4) is the book's: see learner_service.h.
//
// Thread-safety: none of its own. LearnerService calls it under its mutex;
// the checks below (CheckStreamHeader, CheckChunk) are pure and are called
// before that lock is taken.
#ifndef SHRINKRL_LEARNER_RPC_BATCH_BOOK_H_
#define SHRINKRL_LEARNER_RPC_BATCH_BOOK_H_

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "common/envs/env.h"
#include "common/policy_snapshot.h"
#include "common/trajectory.h"
#include "learner/training_loop.h"
#include "proto/learner.pb.h"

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
  // A grant that has seen no chunk for this long is taken back and granted
  // to the other actors (--grant-timeout); zero: never.
  absl::Duration grant_timeout = absl::Seconds(60);
  // The most steps the open batch buffers; a chunk that would pass it is
  // RESOURCE_EXHAUSTED (the actor reconnects after a backoff). 0: 4 ×
  // batch_steps + kMaxChunkSteps.
  int64_t max_open_steps = 0;
  // Every RPC must carry this token (rpc::Authorize); empty: none needed.
  std::string auth_token = {};
};

// The checks PushTrajectories applies to a stream's header and, before it
// looks at the batch, to each chunk (task, shapes, finiteness, actor id).
// CheckChunk returns the chunk converted from the wire.
absl::Status CheckStreamHeader(const LoadedTask& task,
                               const proto::StreamHeader& header);
absl::StatusOr<TrajectoryChunk> CheckChunk(const LoadedTask& task,
                                           const proto::StreamHeader& header,
                                           const proto::TrajectoryChunk& wire);

class BatchBook {
 public:
  BatchBook(std::shared_ptr<const LoadedTask> task,
            const LearnerServiceOptions& options);

  // A Subscribe request: the actor's id (its own, or the lowest never seen
  // for a negative one), INVALID_ARGUMENT for another task, ALREADY_EXISTS
  // for an id that is subscribed.
  absl::StatusOr<int> Subscribe(const proto::SubscribeRequest& request);
  // What a new subscriber is sent first, if anything: the end of the run,
  // or the published policy (with no grant until Rebalance gives one).
  std::optional<proto::PolicyUpdate> FirstUpdate(int actor_id) const;
  // The subscription of `actor_id` ended: its push stream's chunks are
  // stale from now on, and what it still owed is granted afresh.
  void Unsubscribe(int actor_id);
  int actors() const { return static_cast<int>(subscription_of_.size()); }

  // Ties a push stream with this (checked) header to its actor's live
  // subscription: that subscription's serial, FAILED_PRECONDITION when the
  // id is not subscribed, ALREADY_EXISTS when the subscription already has
  // a push stream. ReleasePush undoes it when the push stream ends.
  absl::StatusOr<int64_t> BindPush(const proto::StreamHeader& header);
  void ReleasePush(int64_t subscription);
  // Files one chunk of the push stream bound to `subscription`, given what
  // CheckChunk said of it: true when admitted, false when stale; an error
  // ends the stream (INVALID_ARGUMENT, FAILED_PRECONDITION for an ended
  // subscription, RESOURCE_EXHAUSTED for a full open batch).
  absl::StatusOr<bool> Offer(const proto::StreamHeader& header,
                             int64_t subscription,
                             absl::StatusOr<TrajectoryChunk> checked);

  // Publishes `snapshot` and opens its batch; the chunks the lag still
  // admits stay in it, the others are counted stale ("superseded").
  void Open(const PolicySnapshot& snapshot);
  // True once min_actors were subscribed at some Open (grants start then).
  bool StartGranting();
  // The published policy for every subscriber, with an unbounded grant
  // (-1) under --max-policy-lag > 0 and none otherwise.
  std::vector<proto::PolicyUpdate> PolicyForAll() const;
  // Grants the steps the batch still lacks to the subscribers that may be
  // granted (not barred by RevokeSilentGrants): the updates that carry the
  // new grants (none when nothing is lacking).
  std::vector<proto::PolicyUpdate> Rebalance();
  // Takes back what each actor still owes of a grant that has seen no chunk
  // of it for grant_timeout (counted from the grant or the actor's last
  // chunk, whichever is later), so that Rebalance grants it to the others;
  // that actor is barred from new grants until it pushes again, and its
  // chunks of this version beyond what it was granted are stale
  // ("grant_revoked"). A grant that no other actor could take stays, said
  // once per batch. Without --max-policy-lag only.
  void RevokeSilentGrants(absl::Time now = absl::Now());
  // The open batch holds batch_steps steps and nobody owes any.
  bool Complete() const;
  // Logs, once per batch, each actor that owes steps and sent nothing for
  // silent_after.
  void LogSilentActors();
  // Takes the open batch (Complete() first): ordered by actor id, each
  // actor's chunks in the order they came, with its lag statistics.
  CollectedBatch Close(int64_t version);

  // The run is over: the update that tells every subscriber so.
  std::vector<proto::PolicyUpdate> Finish();

  int64_t open_steps() const { return open_steps_; }
  // What Status answers, less the refused calls (counted by the service),
  // and the rejected and stale chunks by reason (rejected: invalid,
  // batch_full; stale: restarted, too_old, batch_closed, superseded,
  // unsubscribed, grant_revoked).
  struct Counters {
    proto::LearnerStatus status;
    std::map<std::string, int64_t> rejected_by_reason, stale_by_reason;
  };
  Counters counters() const;
  // "chunks accepted A rejected R stale S (T steps); steps by actor 0=N ...".
  std::string Summary() const;

 private:
  struct Grant {
    int64_t granted = 0;   // Steps asked of the actor for this version.
    int64_t received = 0;  // Steps of this version accepted from it.
    absl::Time since = absl::InfinitePast();  // Of its newest grant.
    bool revoked = false;  // RevokeSilentGrants took some of it back.
  };

  proto::PolicyUpdate MakeUpdate(int actor_id, int64_t grant) const;
  // Counts a dropped chunk of `steps` steps as stale for `reason`.
  void CountStale(const char* reason, int64_t steps);
  int64_t Outstanding() const;
  // Subscribers that Rebalance may grant steps to.
  int64_t Grantees() const;

  const std::shared_ptr<const LoadedTask> task_;
  const LearnerServiceOptions options_;
  const int64_t max_open_steps_;

  bool published_ = false;   // A version is out.
  bool collecting_ = false;  // Its batch is open.
  bool granting_ = false;    // min_actors were reached.
  bool finished_ = false;
  proto::Policy policy_;
  // Each live subscription's serial, by actor id, and the serials whose
  // subscription has a push stream open.
  std::map<int, int64_t> subscription_of_;
  std::set<int64_t> pushing_;
  int64_t last_subscription_ = 0;
  std::set<int> known_ids_;
  std::map<int, Grant> grants_;  // This version's.
  std::map<int, absl::Time> last_chunk_;
  std::set<int> said_silent_;
  // Actors whose grant was taken back and who have not pushed since.
  std::set<int> barred_;
  bool said_waiting_ = false;  // For the open batch.
  std::set<int> said_rejected_;
  std::vector<TrajectoryChunk> open_;  // Admitted.
  int64_t open_steps_ = 0;
  int64_t stale_since_batch_ = 0;
  absl::Time last_batch_log_ = absl::InfinitePast();
  // Counters for Status.
  int64_t iterations_ = 0;
  int64_t env_steps_ = 0;
  int64_t accepted_ = 0;
  int64_t rejected_ = 0;
  int64_t stale_chunks_ = 0;
  int64_t stale_steps_ = 0;
  int64_t revoked_grants_ = 0;
  std::map<int, int64_t> steps_by_actor_;
  std::map<std::string, int64_t> rejected_by_reason_;
  std::map<std::string, int64_t> stale_by_reason_;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_RPC_BATCH_BOOK_H_
