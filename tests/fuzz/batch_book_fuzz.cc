// The learner's batch bookkeeping (learner/rpc/batch_book.h) under any
// order of what its RPCs and the training loop do: actors subscribing
// (with their own, a taken or no id) and leaving, push streams bound and
// released, chunks of any length, version, actor, run and validity offered
// on live and ended streams, versions published, grants rebalanced and
// batches closed. The input is read as that sequence of calls. After every
// call the book must agree with a model of what it was told: every offer
// counted once, the open batch within its bound and equal to what was
// admitted, grants only to subscribed actors, and a closed batch ordered by
// actor, of versions the lag admits. Silent grants are taken back as the
// model predicts (with its grants and who owes), a barred actor is granted
// nothing until it pushes, and no chunk of the open version that no grant
// covers after a revocation enters the batch.
#include <fuzzer/FuzzedDataProvider.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <map>
#include <set>
#include <vector>

#include "absl/time/clock.h"
#include "common/check.h"
#include "learner/rpc/batch_book.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using namespace shrinkrl;

constexpr int kIds = 4;  // Actor ids 0..3 (and -1: "assign me one").

int64_t Sum(const std::map<std::string, int64_t>& by_reason) {
  int64_t n = 0;
  for (const auto& [reason, count] : by_reason) n += count;
  return n;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider in(data, size);
  const LoadedTask& task = *fuzz::Task();
  const int max_policy_lag = in.ConsumeIntegralInRange(0, 2);
  const LearnerServiceOptions options{
      .run_id = "run",
      .batch_steps = in.ConsumeIntegralInRange(1, 300),
      .max_policy_lag = max_policy_lag,
      .min_actors = in.ConsumeIntegralInRange(0, 3),
      .max_open_steps = in.ConsumeIntegralInRange(0, 900)};
  BatchBook book(fuzz::Task(), options);
  const int64_t bound = options.max_open_steps > 0
                            ? options.max_open_steps
                            : 4 * int64_t{options.batch_steps} + kMaxChunkSteps;

  std::set<int> subscribed;                // What the book was told.
  std::map<int64_t, int> streams;          // Bound push streams -> actor id.
  int64_t version = -1;                    // Newest published.
  int64_t offers = 0, admitted_steps = 0;  // Admitted since the last close.
  bool collecting = false;                 // A batch is open.
  struct Grant {
    int64_t granted = 0, received = 0;
    bool revoked = false;
  };
  std::map<int, Grant> grants;  // The open version's, by actor.
  std::set<int> barred;         // Revoked, and not pushed since.
  int64_t revoked = 0;
  const auto grantees = [&] {
    int n = 0;
    for (int id : subscribed) n += !barred.contains(id);
    return n;
  };
  for (int call = 0; call < 64 && in.remaining_bytes() > 0; ++call) {
    switch (in.ConsumeIntegralInRange(0, 8)) {
      case 0: {  // Subscribe.
        proto::SubscribeRequest r;
        r.set_actor_id(in.ConsumeIntegralInRange(-1, kIds - 1));
        r.set_env_id(in.ConsumeBool() ? task.spec().id : "walker2d");
        r.set_spec_hash(task.spec_hash());
        const absl::StatusOr<int> id = book.Subscribe(r);
        if (id.ok()) {
          SHRINKRL_CHECK(subscribed.insert(*id).second,
                         "an id is subscribed once at a time");
        }
        break;
      }
      case 1: {  // A Subscribe stream ends.
        const int id = in.ConsumeIntegralInRange(0, kIds - 1);
        if (subscribed.erase(id) > 0) {
          book.Unsubscribe(id);
          barred.erase(id);
          if (grants.contains(id)) grants[id].granted = grants[id].received;
        }
        break;
      }
      case 2: {  // A push stream's header.
        proto::StreamHeader h;
        h.set_actor_id(in.ConsumeIntegralInRange(0, kIds - 1));
        const absl::StatusOr<int64_t> serial = book.BindPush(h);
        SHRINKRL_CHECK(
            serial.ok() || !subscribed.contains(h.actor_id()) ||
                serial.status().code() == absl::StatusCode::kAlreadyExists,
            "a subscribed actor's first push stream is bound");
        if (serial.ok()) {
          SHRINKRL_CHECK(subscribed.contains(h.actor_id()),
                         "only a subscribed actor's push stream is bound");
          streams[*serial] = h.actor_id();
        }
        break;
      }
      case 3: {  // A push stream ends.
        if (streams.empty()) break;
        auto it = std::next(streams.begin(), in.ConsumeIntegralInRange<size_t>(
                                                 0, streams.size() - 1));
        book.ReleasePush(it->first);
        streams.erase(it);
        break;
      }
      case 4: {  // A chunk on a bound stream (or on a made-up serial).
        int64_t serial = in.ConsumeIntegralInRange<int64_t>(0, 40);
        int id = in.ConsumeIntegralInRange(0, kIds - 1);
        if (!streams.empty() && in.ConsumeBool()) {
          auto it = std::next(
              streams.begin(),
              in.ConsumeIntegralInRange<size_t>(0, streams.size() - 1));
          serial = it->first;
          id = it->second;
        }
        proto::StreamHeader h;
        h.set_actor_id(id);
        h.set_run_id(in.ConsumeIntegralInRange(0, 7) == 0 ? "old" : "run");
        const int steps = in.ConsumeIntegralInRange(1, 400);
        TrajectoryChunk chunk = fuzz::MakeChunk(steps, id);
        chunk.policy_version =
            version + 1 - in.ConsumeIntegralInRange<int64_t>(0, 4);
        absl::StatusOr<TrajectoryChunk> checked = std::move(chunk);
        if (in.ConsumeIntegralInRange(0, 7) == 0) {
          checked = absl::InvalidArgumentError("made invalid by the fuzzer");
        }
        const int64_t chunk_version =
            checked.ok() ? checked->policy_version : -1;
        const Grant grant = grants.contains(id) ? grants[id] : Grant{};
        const bool uncovered =
            chunk_version == version &&
            (barred.contains(id) ||
             (grant.revoked && grant.received >= grant.granted));
        const int64_t before = book.open_steps();
        const absl::StatusOr<bool> admitted =
            book.Offer(h, serial, std::move(checked));
        ++offers;
        const bool in_batch = admitted.ok() && *admitted;
        SHRINKRL_CHECK(book.open_steps() == before + (in_batch ? steps : 0),
                       "the open batch grows by what is admitted, only");
        SHRINKRL_CHECK(!(in_batch && uncovered),
                       "no grant covers it after a revocation: not admitted");
        // It reached its live subscription: it has pushed again.
        if (admitted.ok() || absl::IsResourceExhausted(admitted.status())) {
          barred.erase(id);
        }
        if (in_batch) admitted_steps += steps;
        if (in_batch && chunk_version == version) grants[id].received += steps;
        break;
      }
      case 5: {  // The training loop publishes the next version.
        PolicySnapshot snapshot;
        snapshot.version = ++version;
        const int64_t before = book.open_steps();
        book.Open(snapshot);
        SHRINKRL_CHECK(book.open_steps() <= before,
                       "publishing never adds steps");
        admitted_steps = book.open_steps();
        collecting = true;
        grants.clear();
        if (book.StartGranting()) {
          for (const proto::PolicyUpdate& u : book.PolicyForAll()) {
            SHRINKRL_CHECK(subscribed.contains(u.actor_id()),
                           "the policy goes to subscribers");
          }
        }
        break;
      }
      case 6: {  // A rebalance.
        for (const proto::PolicyUpdate& u : book.Rebalance()) {
          SHRINKRL_CHECK(subscribed.contains(u.actor_id()) &&
                             u.grant_steps() > 0 && max_policy_lag == 0,
                         "grants go to subscribers, without a lag only");
          SHRINKRL_CHECK(!barred.contains(u.actor_id()),
                         "a barred actor is granted nothing");
          grants[u.actor_id()].granted += u.grant_steps();
        }
        break;
      }
      case 7: {  // The batch closes once it is complete.
        if (version < 0 || !book.Complete()) break;
        const int64_t open = book.open_steps();
        SHRINKRL_CHECK(open >= options.batch_steps, "a complete batch is full");
        const int64_t env_steps = book.counters().status.env_steps();
        const CollectedBatch batch = book.Close(version);
        int64_t steps = 0;
        for (size_t i = 0; i < batch.chunks.size(); ++i) {
          const TrajectoryChunk& c = batch.chunks[i];
          SHRINKRL_CHECK(i == 0 || batch.chunks[i - 1].actor_id <= c.actor_id,
                         "the batch is ordered by actor id");
          SHRINKRL_CHECK(c.policy_version <= version && c.policy_version >= 0 &&
                             c.policy_version >= version - max_policy_lag,
                         "the batch holds published versions the lag admits");
          steps += c.length();
        }
        SHRINKRL_CHECK(
            steps == open && steps == admitted_steps &&
                book.counters().status.env_steps() == env_steps + steps &&
                book.open_steps() == 0,
            "the closed batch is what was open, all of it");
        admitted_steps = 0;
        collecting = false;
        break;
      }
      case 8: {  // Silent grants taken back: all of them, or none yet.
        const bool all = in.ConsumeBool();
        book.RevokeSilentGrants(all ? absl::InfiniteFuture() : absl::Now());
        if (all && collecting && max_policy_lag == 0) {
          for (int id : subscribed) {
            Grant& g = grants[id];
            if (g.received >= g.granted || grantees() <= 1) continue;
            g.granted = g.received;
            g.revoked = true;
            barred.insert(id);
            ++revoked;
          }
        }
        SHRINKRL_CHECK(book.counters().status.revoked_grants() == revoked,
                       "the grants taken back are those that owed steps, "
                       "while another actor could take them");
        break;
      }
    }
    SHRINKRL_CHECK(book.open_steps() <= bound,
                   "the open batch keeps its bound");
    SHRINKRL_CHECK(book.actors() == static_cast<int>(subscribed.size()),
                   "the book counts the subscribers it was told of");
    const BatchBook::Counters c = book.counters();
    const proto::LearnerStatus& s = c.status;
    SHRINKRL_CHECK(s.rejected_chunks() == Sum(c.rejected_by_reason) &&
                       s.stale_chunks() == Sum(c.stale_by_reason),
                   "the reasons add up to the counts");
    const int64_t superseded = c.stale_by_reason.contains("superseded")
                                   ? c.stale_by_reason.at("superseded")
                                   : 0;
    SHRINKRL_CHECK(s.accepted_chunks() + s.rejected_chunks() +
                           s.stale_chunks() - superseded ==
                       offers,
                   "every offer is counted once");
  }
  return 0;
}
