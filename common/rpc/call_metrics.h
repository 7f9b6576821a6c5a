// Server-side call metrics: a gRPC server interceptor (StartServer's
// `call_metrics`) times every call a server handles, from its start to its
// end, by method, and counts the calls by method and status code, for
// Prometheus (AddTo). A stream's time is the stream's whole life. A call
// that ends without a status sent (the peer cancelled or went away) counts
// as CANCELLED.
//
// Thread-safety: ServerCallMetrics is thread-safe; gRPC's threads record
// into it while scrapes read it. It must outlive the servers it times.
#ifndef SHRINKRL_COMMON_RPC_CALL_METRICS_H_
#define SHRINKRL_COMMON_RPC_CALL_METRICS_H_

#include <grpcpp/support/server_interceptor.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "common/metrics.h"

namespace shrinkrl::rpc {

class ServerCallMetrics {
 public:
  // Method names are a peer's choice: past this many distinct ones, calls
  // count under method "other" (a peer cannot grow the families unbounded).
  static constexpr int kMaxMethods = 32;

  void Record(const std::string& method, grpc::StatusCode code, double seconds)
      ABSL_LOCKS_EXCLUDED(mu_);
  // shrinkrl_rpc_server_handling_seconds{method} (histogram) and
  // shrinkrl_rpc_server_handled_total{method,code}.
  void AddTo(metrics::Registry* registry) const;
  // For grpc::ServerBuilder::experimental().SetInterceptorCreators.
  std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
  InterceptorFactory();

 private:
  mutable absl::Mutex mu_;
  std::map<std::string, metrics::Histogram> seconds_ ABSL_GUARDED_BY(mu_);
  std::map<std::pair<std::string, std::string>, uint64_t> handled_
      ABSL_GUARDED_BY(mu_);
};

}  // namespace shrinkrl::rpc

#endif  // SHRINKRL_COMMON_RPC_CALL_METRICS_H_
