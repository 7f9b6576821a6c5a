#include "actor/rpc/actor_metrics.h"

#include <string>

namespace shrinkrl {

void AddActorMetrics(metrics::Registry* registry, const ActorClient* client) {
  // One sample labelled with the actor's id (-1 until the learner assigns
  // one).
  const auto add = [&](metrics::Type type, const char* name, const char* help,
                       auto field) {
    registry->Add(name, type, help, [client, field](metrics::SampleSink& sink) {
      const ActorRunSummary s = client->live_summary();
      sink.Add({{"actor_id", std::to_string(s.actor_id)}},
               static_cast<double>(field(s)));
    });
  };
  add(metrics::Type::kCounter, "shrinkrl_actor_env_steps_total",
      "Environment steps collected by this process.",
      [](const ActorRunSummary& s) { return s.steps; });
  add(metrics::Type::kCounter, "shrinkrl_actor_chunks_sent_total",
      "Trajectory chunks written to the learner's push stream.",
      [](const ActorRunSummary& s) { return s.chunks_sent; });
  add(metrics::Type::kCounter, "shrinkrl_actor_connections_total",
      "Sessions with the learner that received at least one policy version.",
      [](const ActorRunSummary& s) { return s.connections; });
  add(metrics::Type::kGauge, "shrinkrl_actor_policy_version",
      "The policy version the actor collects under (-1: none yet).",
      [](const ActorRunSummary& s) { return s.policy_version; });
}

}  // namespace shrinkrl
