// The shrinkrl_actor_* families of an actor process for --metrics-listen,
// sampled from ActorClient::live_summary() at every scrape.
//
// Thread-safety: as live_summary(); `client` must outlive the registry's
// scrapes.
#ifndef SHRINKRL_ACTOR_RPC_ACTOR_METRICS_H_
#define SHRINKRL_ACTOR_RPC_ACTOR_METRICS_H_

#include "actor/rpc/actor_client.h"
#include "common/metrics.h"

namespace shrinkrl {

void AddActorMetrics(metrics::Registry* registry, const ActorClient* client);

}  // namespace shrinkrl

#endif  // SHRINKRL_ACTOR_RPC_ACTOR_METRICS_H_
