// The shrinkrl_model_server_* families of a model server process for
// --metrics-listen (replay size, the served model's losses, trainings),
// sampled from ModelServer::Status() at every scrape.
//
// Thread-safety: as Status() (the server's mutex); `server` must outlive
// the registry's scrapes.
#ifndef SHRINKRL_MODEL_SERVER_MODEL_SERVER_METRICS_H_
#define SHRINKRL_MODEL_SERVER_MODEL_SERVER_METRICS_H_

#include "common/metrics.h"
#include "model_server/model_server.h"

namespace shrinkrl {

void AddModelServerMetrics(metrics::Registry* registry,
                           const ModelServer* server);

}  // namespace shrinkrl

#endif  // SHRINKRL_MODEL_SERVER_MODEL_SERVER_METRICS_H_
