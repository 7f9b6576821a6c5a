#include "common/rpc/rpc.h"

#include <grpcpp/ext/health_check_service_server_builder_option.h>
#include <grpcpp/health_check_service_interface.h>
#include <signal.h>

#include <algorithm>
#include <cstdio>
#include <mutex>

#include "absl/strings/escaping.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/file_util.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace shrinkrl::rpc {
namespace {

constexpr int kKeepaliveMs = 10'000;
constexpr int kKeepaliveTimeoutMs = 5'000;

std::atomic<bool> g_stop{false};

void OnStopSignal(int) { g_stop.store(true); }

std::mutex& LogMutex() {
  static std::mutex* mu = new std::mutex;
  return *mu;
}
std::string& LogName() {
  static std::string* name = new std::string("shrinkrl");
  return *name;
}

}  // namespace

absl::Status CheckAddress(const std::string& flag, const std::string& address,
                          bool listening) {
  const size_t colon = address.rfind(':');
  const auto bad = [&](const std::string& why) {
    return absl::InvalidArgumentError(
        absl::StrCat(flag, " '", address, "': ", why, "; expected HOST:PORT",
                     listening ? " (port 0 picks a free one)" : ""));
  };
  if (colon == std::string::npos || colon == 0) return bad("no host");
  const std::string host = address.substr(0, colon);
  if (host.find(':') != std::string::npos &&
      !(host.front() == '[' && host.back() == ']')) {
    return bad("an IPv6 host needs brackets, e.g. [::1]:50051");
  }
  int port = -1;
  if (!absl::SimpleAtoi(address.substr(colon + 1), &port) || port < 0 ||
      port > 65535) {
    return bad("the port is not a number in 0..65535");
  }
  if (port == 0 && !listening) return bad("port 0 is not a server's port");
  return absl::OkStatus();
}

absl::StatusOr<StartedServer> StartServer(
    const std::string& listen, const std::vector<grpc::Service*>& services,
    const Security& security, ServerCallMetrics* call_metrics) {
  if (const std::string risk = InsecureExposure(listen, security);
      !risk.empty()) {
    if (security.refuse_insecure) {
      return absl::FailedPreconditionError(
          absl::StrCat(risk, "; refused (--refuse-insecure)"));
    }
    Log("WARNING: %s", risk);
  }
  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  StartedServer started;
  builder.AddListeningPort(listen, ServerCredentialsFor(security),
                           &started.port);
  builder.SetMaxReceiveMessageSize(kMaxMessageBytes);
  builder.SetMaxSendMessageSize(kMaxMessageBytes);
  // gRPC sets SO_REUSEPORT by default, so a second server on a busy port
  // would start and split the connections with the first: refuse instead.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, kKeepaliveMs);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS,
                             kKeepaliveTimeoutMs);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  builder.AddChannelArgument(
      GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, kKeepaliveMs / 2);
  for (grpc::Service* service : services) builder.RegisterService(service);
  if (call_metrics != nullptr) {
    std::vector<
        std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>>
        creators;
    creators.push_back(call_metrics->InterceptorFactory());
    builder.experimental().SetInterceptorCreators(std::move(creators));
  }
  started.server = builder.BuildAndStart();
  if (started.server == nullptr || started.port == 0) {
    return absl::UnavailableError(
        absl::StrCat("--listen '", listen,
                     "': cannot listen there (address in use or not local?)"));
  }
  return started;
}

absl::Status WritePortFile(const std::string& path, int port) {
  return WriteFileAtomically(path, absl::StrCat(port, "\n"));
}

std::shared_ptr<grpc::Channel> MakeChannel(const std::string& address,
                                           const Security& security) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(kMaxMessageBytes);
  args.SetMaxSendMessageSize(kMaxMessageBytes);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, kKeepaliveMs);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, kKeepaliveTimeoutMs);
  args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  args.SetInt(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 200);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 2000);
  std::shared_ptr<grpc::ChannelCredentials> credentials =
      ChannelCredentialsFor(security, &args);
  if (security.token.empty()) {
    return grpc::CreateCustomChannel(address, credentials, args);
  }
  std::vector<
      std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>>
      interceptors;
  interceptors.push_back(TokenInterceptorFactory(security.token));
  return grpc::experimental::CreateCustomChannelWithInterceptors(
      address, credentials, args, std::move(interceptors));
}

std::string PeerText(std::string_view text) {
  constexpr size_t kQuoted = 40;
  std::string shown = absl::CHexEscape(
      absl::string_view(text.data(), std::min(text.size(), kQuoted)));
  if (text.size() > kQuoted)
    absl::StrAppend(&shown, "... (", text.size(), " bytes)");
  return shown;
}

absl::Status FromGrpc(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                      status.error_message());
}

grpc::Status ToGrpc(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()),
                      std::string(status.message()));
}

absl::Duration Backoff::Next() {
  const absl::Duration wait = next_;
  next_ = std::min(next_ * 2, max_);
  ++attempts_;
  return wait;
}

absl::Status CheckHealth(const std::string& address, absl::Duration timeout,
                         const Security& security) {
  if (absl::Status s = CheckAddress("address", address, false); !s.ok()) {
    return s;
  }
  auto stub = grpc::health::v1::Health::NewStub(MakeChannel(address, security));
  grpc::ClientContext context;
  context.set_deadline(Deadline(timeout));
  context.set_wait_for_ready(true);
  grpc::health::v1::HealthCheckRequest request;
  grpc::health::v1::HealthCheckResponse response;
  const grpc::Status status = stub->Check(&context, request, &response);
  if (!status.ok()) {
    return absl::UnavailableError(absl::StrCat(
        address, ": no health answer within ", absl::FormatDuration(timeout),
        " (", status.error_message(), ")"));
  }
  if (response.status() != grpc::health::v1::HealthCheckResponse::SERVING) {
    return absl::UnavailableError(
        absl::StrCat(address, ": health status ",
                     grpc::health::v1::HealthCheckResponse::ServingStatus_Name(
                         response.status())));
  }
  return absl::OkStatus();
}

void SetLogName(const std::string& name) {
  std::lock_guard<std::mutex> lock(LogMutex());
  LogName() = name;
}

void LogLine(const std::string& message) {
  const std::string time = absl::FormatTime("%Y-%m-%dT%H:%M:%E3SZ", absl::Now(),
                                            absl::UTCTimeZone());
  std::lock_guard<std::mutex> lock(LogMutex());
  std::fprintf(stderr, "%s %s: %s\n", time.c_str(), LogName().c_str(),
               message.c_str());
  std::fflush(stderr);
}

void InstallStopHandler() {
  struct sigaction action = {};
  action.sa_handler = OnStopSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
}

bool StopRequested() { return g_stop.load(); }

bool SleepUnlessStopped(absl::Duration d) {
  const absl::Time end = absl::Now() + d;
  while (!StopRequested()) {
    const absl::Duration left = end - absl::Now();
    if (left <= absl::ZeroDuration()) return false;
    absl::SleepFor(std::min(left, absl::Milliseconds(50)));
  }
  return true;
}

}  // namespace shrinkrl::rpc
