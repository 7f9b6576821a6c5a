#include "learner/rpc/learner_metrics.h"

#include <map>
#include <string>

namespace shrinkrl {
namespace {

// One sample per reason, the known ones first (0 until they happen), so
// that every series exists from the first scrape.
void AddByReason(metrics::SampleSink& sink,
                 std::map<std::string, int64_t> counts,
                 std::initializer_list<const char*> known) {
  for (const char* reason : known) counts.try_emplace(reason, 0);
  for (const auto& [reason, count] : counts) {
    sink.Add({{"reason", reason}}, static_cast<double>(count));
  }
}

}  // namespace

void AddLearnerServiceMetrics(metrics::Registry* registry,
                              const LearnerService* service) {
  using metrics::SampleSink;
  using metrics::Type;
  const auto status = [service] { return service->counters().status; };
  registry->AddCounter("shrinkrl_learner_chunks_accepted_total",
                       "Trajectory chunks admitted into a batch.", [status] {
                         return static_cast<double>(status().accepted_chunks());
                       });
  registry->AddCounter(
      "shrinkrl_learner_refused_calls_total",
      "Calls and streams refused before any chunk was looked at (no token, a "
      "Subscribe that does not fit, a bad, repeated or unsubscribed push "
      "header).",
      [status] { return static_cast<double>(status().refused_calls()); });
  registry->Add(
      "shrinkrl_learner_chunks_rejected_total", Type::kCounter,
      "Trajectory chunks refused, by reason: invalid (INVALID_ARGUMENT: "
      "shapes, values, task, unpublished version) or batch_full "
      "(RESOURCE_EXHAUSTED).",
      [service](SampleSink& sink) {
        AddByReason(sink, service->counters().rejected_by_reason,
                    {"invalid", "batch_full"});
      });
  registry->Add(
      "shrinkrl_learner_chunks_stale_total", Type::kCounter,
      "Trajectory chunks dropped as stale, by reason: restarted (a stream "
      "from before a learner restart), too_old (a version the lag no longer "
      "admits), batch_closed (its version's batch had closed), superseded "
      "(buffered, then too old for the next batch), unsubscribed (sent "
      "after its actor's subscription ended) or grant_revoked (beyond what "
      "its actor was granted once its grant was taken back).",
      [service](SampleSink& sink) {
        AddByReason(sink, service->counters().stale_by_reason,
                    {"restarted", "too_old", "batch_closed", "superseded",
                     "unsubscribed", "grant_revoked"});
      });
  registry->AddCounter(
      "shrinkrl_learner_grants_revoked_total",
      "Grants taken back from an actor that sent nothing for "
      "--grant-timeout, and granted to the other actors.",
      [status] { return static_cast<double>(status().revoked_grants()); });
  registry->AddCounter("shrinkrl_learner_stale_steps_total",
                       "Environment steps of the stale chunks.", [status] {
                         return static_cast<double>(status().stale_steps());
                       });
  registry->AddGauge("shrinkrl_learner_connected_actors",
                     "Actors subscribed to policy updates now.", [status] {
                       return static_cast<double>(status().actors());
                     });
  registry->AddGauge(
      "shrinkrl_learner_policy_version",
      "The policy version batches are being collected for (-1: none yet).",
      [status] { return static_cast<double>(status().version()); });
  registry->AddGauge(
      "shrinkrl_learner_open_batch_steps",
      "Environment steps accepted into the open batch.",
      [status] { return static_cast<double>(status().batch_steps()); });
  registry->Add("shrinkrl_learner_actor_steps_total", Type::kCounter,
                "Environment steps that entered batches, by actor.",
                [service](SampleSink& sink) {
                  const LearnerService::Counters c = service->counters();
                  const auto& by_actor = c.status.steps_by_actor();
                  for (const auto& [id, steps] : std::map<int, int64_t>(
                           by_actor.begin(), by_actor.end())) {
                    sink.Add({{"actor_id", std::to_string(id)}},
                             static_cast<double>(steps));
                  }
                });
}

}  // namespace shrinkrl
