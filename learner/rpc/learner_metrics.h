// The shrinkrl_learner_* families of the learner's gRPC service (chunks by
// outcome and reason, actors, versions) for --metrics-listen, sampled from
// LearnerService::counters() at every scrape.
//
// Thread-safety: as counters() (the service's mutex); `service` must
// outlive the registry's scrapes.
#ifndef SHRINKRL_LEARNER_RPC_LEARNER_METRICS_H_
#define SHRINKRL_LEARNER_RPC_LEARNER_METRICS_H_

#include "common/metrics.h"
#include "learner/rpc/learner_service.h"

namespace shrinkrl {

void AddLearnerServiceMetrics(metrics::Registry* registry,
                              const LearnerService* service);

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_RPC_LEARNER_METRICS_H_
