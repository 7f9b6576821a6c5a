#include "common/rpc/call_metrics.h"

#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace shrinkrl::rpc {
namespace {

namespace ge = grpc::experimental;

// One per call: gRPC creates it when the call starts and destroys it when
// the call is done.
class CallTimer : public ge::Interceptor {
 public:
  CallTimer(ServerCallMetrics* metrics, std::string method)
      : metrics_(metrics), method_(std::move(method)), start_(absl::Now()) {}
  ~CallTimer() override {
    metrics_->Record(method_, code_,
                     absl::ToDoubleSeconds(absl::Now() - start_));
  }

  void Intercept(ge::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            ge::InterceptionHookPoints::PRE_SEND_STATUS)) {
      code_ = methods->GetSendStatus().error_code();
    }
    methods->Proceed();
  }

 private:
  ServerCallMetrics* const metrics_;
  const std::string method_;
  const absl::Time start_;
  grpc::StatusCode code_ = grpc::StatusCode::CANCELLED;
};

class CallTimerFactory : public ge::ServerInterceptorFactoryInterface {
 public:
  explicit CallTimerFactory(ServerCallMetrics* metrics) : metrics_(metrics) {}
  ge::Interceptor* CreateServerInterceptor(ge::ServerRpcInfo* info) override {
    return new CallTimer(metrics_, info->method());
  }

 private:
  ServerCallMetrics* const metrics_;
};

// "OK", "CANCELLED", ...: gRPC's codes are absl's, number for number.
std::string CodeName(grpc::StatusCode code) {
  std::string name =
      absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
  return name.empty() ? std::to_string(static_cast<int>(code)) : name;
}

}  // namespace

void ServerCallMetrics::Record(const std::string& method, grpc::StatusCode code,
                               double seconds) {
  absl::MutexLock lock(&mu_);
  auto it = seconds_.find(method);
  if (it == seconds_.end()) {
    const bool room = static_cast<int>(seconds_.size()) < kMaxMethods;
    it = seconds_.try_emplace(room ? method : "other").first;
  }
  it->second.Observe(seconds);
  ++handled_[{it->first, CodeName(code)}];
}

void ServerCallMetrics::AddTo(metrics::Registry* registry) const {
  registry->Add("shrinkrl_rpc_server_handling_seconds",
                metrics::Type::kHistogram,
                "Wall time of the calls this server handled, from the start "
                "of each call to its end (a stream's whole life), by method.",
                [this](metrics::SampleSink& sink) {
                  absl::MutexLock lock(&mu_);
                  for (const auto& [method, histogram] : seconds_) {
                    sink.AddHistogram({{"method", method}}, histogram.Read());
                  }
                });
  registry->Add("shrinkrl_rpc_server_handled_total", metrics::Type::kCounter,
                "Calls this server handled, by method and status code "
                "(CANCELLED: ended without a status sent).",
                [this](metrics::SampleSink& sink) {
                  absl::MutexLock lock(&mu_);
                  for (const auto& [key, count] : handled_) {
                    sink.Add({{"method", key.first}, {"code", key.second}},
                             static_cast<double>(count));
                  }
                });
}

std::unique_ptr<ge::ServerInterceptorFactoryInterface>
ServerCallMetrics::InterceptorFactory() {
  return std::make_unique<CallTimerFactory>(this);
}

}  // namespace shrinkrl::rpc
