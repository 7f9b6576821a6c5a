// --metrics-listen, which every process shares (common/metrics_http.h).
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "common/metrics_http.h"
#include "common/rpc/rpc.h"
#include "deploy/cli/commands.h"

namespace shrinkrl::cli {

void AddMetricsFlag(CLI::App* app, std::string* listen) {
  app->add_option("--metrics-listen", *listen,
                  "Serve Prometheus metrics (text format 0.0.4) at "
                  "http://HOST:PORT/metrics; HOST defaults to 127.0.0.1 "
                  "(:PORT or PORT), port 0 picks a free one (logged). Off "
                  "when not given (docs/deploy.md, Metrics)")
      ->group("Monitoring")
      ->check([](const std::string& value) {
        const auto parsed = metrics::ParseListenAddress(value);
        // CLI11 names the flag itself.
        return parsed.ok()
                   ? std::string()
                   : std::string(absl::StripPrefix(parsed.status().message(),
                                                   "--metrics-listen "));
      });
}

absl::StatusOr<std::unique_ptr<metrics::HttpServer>> StartMetrics(
    const std::string& listen, const std::string& role,
    metrics::Registry* registry) {
  if (listen.empty()) return nullptr;
  registry->Add("shrinkrl_build_info", metrics::Type::kGauge,
                "Always 1, labelled with the process's role and version.",
                [role](metrics::SampleSink& sink) {
                  sink.Add({{"role", role}, {"version", SHRINKRL_VERSION}}, 1);
                });
  absl::StatusOr<std::unique_ptr<metrics::HttpServer>> server =
      metrics::HttpServer::Start(listen, registry);
  if (server.ok()) rpc::Log("metrics on %s", (*server)->url());
  return server;
}

}  // namespace shrinkrl::cli
