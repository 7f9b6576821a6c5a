// The HTTP endpoint of --metrics-listen: a minimal blocking HTTP/1.0-style
// server on POSIX sockets that answers GET /metrics with a Registry's text
// (Content-Type: text/plain; version=0.0.4), every other path 404, and closes
// each connection after one answer. Requests are bounded in size and time.
//
// One thread owned by the server handles one connection at a time; the
// destructor stops and joins it. The registry must outlive the server.
#ifndef SHRINKRL_COMMON_METRICS_HTTP_H_
#define SHRINKRL_COMMON_METRICS_HTTP_H_

#include <memory>
#include <string>
#include <thread>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "common/metrics.h"

namespace shrinkrl::metrics {

struct HttpServerOptions {
  size_t max_request_bytes = 8192;  // Request line and headers.
  absl::Duration read_timeout = absl::Seconds(5);
};

// `listen` as given to --metrics-listen: HOST:PORT, [IPV6]:PORT, :PORT or
// PORT (host 127.0.0.1); port 0 picks a free one. INVALID_ARGUMENT names
// the flag and the address when it does not parse.
absl::StatusOr<std::pair<std::string, int>> ParseListenAddress(
    const std::string& listen);

class HttpServer {
 public:
  // Binds and starts serving. Errors name --metrics-listen and the address.
  static absl::StatusOr<std::unique_ptr<HttpServer>> Start(
      const std::string& listen, const Registry* registry,
      HttpServerOptions options = {});
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  int port() const { return port_; }
  // "http://HOST:PORT/metrics" with the bound port.
  const std::string& url() const { return url_; }

 private:
  HttpServer(const Registry* registry, HttpServerOptions options, int fd,
             int port, std::string url);
  void Serve();
  void Handle(int client);

  const Registry* const registry_;
  const HttpServerOptions options_;
  const int listen_fd_;
  const int port_;
  const std::string url_;
  int wake_[2] = {-1, -1};  // A pipe: the destructor writes to stop Serve.
  std::thread thread_;
};

}  // namespace shrinkrl::metrics

#endif  // SHRINKRL_COMMON_METRICS_HTTP_H_
