// Transport helpers shared by the actor, learner and model-server processes.
//
// Every server listens where --listen says (127.0.0.1 by default), accepts
// messages up to kMaxMessageBytes, sends keepalive pings so that a peer that
// vanished (a cut link, a killed host) ends its streams within ~15 s, and
// serves the standard gRPC health service. Every client channel uses the
// same limits and keepalive; every call sets a deadline (Deadline()).
// Servers and channels take the process's Security (security.h): TLS,
// mutual TLS and the token; the default is plaintext without a token.
#ifndef SHRINKRL_COMMON_RPC_RPC_H_
#define SHRINKRL_COMMON_RPC_RPC_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_format.h"
#include "absl/time/time.h"
#include "common/rpc/call_metrics.h"
#include "common/rpc/security.h"

namespace shrinkrl::rpc {

inline constexpr int kMaxMessageBytes = 64 << 20;
inline constexpr char kDefaultListen[] = "127.0.0.1:0";

// Checks "HOST:PORT" (IPv6 hosts in brackets); the error names `flag`.
// Port 0 ("any free port") only when `listening`.
absl::Status CheckAddress(const std::string& flag, const std::string& address,
                          bool listening);

struct StartedServer {
  std::unique_ptr<grpc::Server> server;
  int port = 0;  // The bound port (the chosen one for port 0).
};

// Starts a server with `services` (and the health service, SERVING) on
// `listen`; the error says the address could not be bound. A `listen`
// reachable from other machines without TLS and a token is warned about
// once (InsecureExposure), or refused with security.refuse_insecure. With
// `call_metrics`, every call the server handles is timed into it.
absl::StatusOr<StartedServer> StartServer(
    const std::string& listen, const std::vector<grpc::Service*>& services,
    const Security& security = {}, ServerCallMetrics* call_metrics = nullptr);

// Writes "<port>\n" to `path` atomically, for launchers that asked for port
// 0 (`--port-file`).
absl::Status WritePortFile(const std::string& path, int port);

// A channel to `address`; with a token in `security`, every call on it
// carries "authorization: Bearer <token>".
std::shared_ptr<grpc::Channel> MakeChannel(const std::string& address,
                                           const Security& security = {});

inline std::chrono::system_clock::time_point Deadline(absl::Duration d) {
  return std::chrono::system_clock::now() + absl::ToChronoMilliseconds(d);
}

// A string a peer sent, as an error or a log line may quote it: its first
// 40 bytes C-escaped, then "... (N bytes)" when it is longer. A peer's
// bytes are never echoed whole (a 64 MiB env_id would be a 64 MiB status).
std::string PeerText(std::string_view text);

absl::Status FromGrpc(const grpc::Status& status);
grpc::Status ToGrpc(const absl::Status& status);

// Exponential backoff between reconnect attempts: initial, doubling, capped.
class Backoff {
 public:
  explicit Backoff(absl::Duration initial = absl::Milliseconds(200),
                   absl::Duration max = absl::Seconds(5))
      : initial_(initial), max_(max), next_(initial) {}
  // The wait before the next attempt (and counts the attempt).
  absl::Duration Next();
  void Reset() {
    next_ = initial_;
    attempts_ = 0;
  }
  int attempts() const { return attempts_; }

 private:
  absl::Duration initial_, max_, next_;
  int attempts_ = 0;
};

// OK when the server at `address` answers the health check SERVING within
// `timeout`; otherwise the error says what happened.
absl::Status CheckHealth(const std::string& address, absl::Duration timeout,
                         const Security& security = {});

// One line on stderr: "<UTC time> <process name>: <message>".
void SetLogName(const std::string& name);
void LogLine(const std::string& message);
template <typename... Args>
void Log(const absl::FormatSpec<Args...>& format, const Args&... args) {
  LogLine(absl::StrFormat(format, args...));
}

// SIGTERM and SIGINT set a flag instead of killing the process; long loops
// poll StopRequested() and wind down.
void InstallStopHandler();
bool StopRequested();
// Sleeps up to `d`, returning early (true) when a stop was requested.
bool SleepUnlessStopped(absl::Duration d);

}  // namespace shrinkrl::rpc

#endif  // SHRINKRL_COMMON_RPC_RPC_H_
