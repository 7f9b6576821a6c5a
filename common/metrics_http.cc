#include "common/metrics_http.h"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"

namespace shrinkrl::metrics {
namespace {

constexpr char kFlag[] = "--metrics-listen";

absl::Status Bad(const std::string& listen, const std::string& why) {
  return absl::InvalidArgumentError(
      absl::StrCat(kFlag, " '", listen, "': ", why,
                   "; expected HOST:PORT, :PORT or PORT (host 127.0.0.1)"));
}

// Milliseconds left until `deadline` for poll, at least 0.
int MillisLeft(absl::Time deadline) {
  return static_cast<int>(
      std::max<int64_t>(0, absl::ToInt64Milliseconds(deadline - absl::Now())));
}

// Writes all of `data` before `deadline`; false when the peer is gone or slow.
bool SendAll(int fd, const std::string& data, absl::Time deadline) {
  size_t sent = 0;
  while (sent < data.size()) {
    pollfd p{.fd = fd, .events = POLLOUT, .revents = 0};
    if (poll(&p, 1, MillisLeft(deadline)) <= 0) return false;
    const ssize_t n =
        send(fd, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    if (n <= 0) return false;
    sent += static_cast<size_t>(n);
  }
  return true;
}

std::string Response(const std::string& status, const std::string& type,
                     const std::string& body, bool head) {
  return absl::StrCat("HTTP/1.1 ", status, "\r\nContent-Type: ", type,
                      "\r\nContent-Length: ", body.size(),
                      "\r\nConnection: close\r\n\r\n", head ? "" : body);
}

std::string TextResponse(const std::string& status) {
  return Response(status, "text/plain; charset=utf-8", status + "\n", false);
}

}  // namespace

absl::StatusOr<std::pair<std::string, int>> ParseListenAddress(
    const std::string& listen) {
  const size_t colon = listen.rfind(':');
  std::string host = colon == std::string::npos ? "" : listen.substr(0, colon);
  const std::string port_text =
      colon == std::string::npos ? listen : listen.substr(colon + 1);
  if (host.empty()) host = "127.0.0.1";
  if (host.front() == '[') {
    if (host.size() < 3 || host.back() != ']') return Bad(listen, "bad host");
    host = host.substr(1, host.size() - 2);
  } else if (host.find(':') != std::string::npos) {
    return Bad(listen, "an IPv6 host needs brackets, e.g. [::1]:9100");
  }
  int port = -1;
  if (!absl::SimpleAtoi(port_text, &port) || port < 0 || port > 65535) {
    return Bad(listen, "the port is not a number in 0..65535");
  }
  return std::make_pair(host, port);
}

absl::StatusOr<std::unique_ptr<HttpServer>> HttpServer::Start(
    const std::string& listen, const Registry* registry,
    HttpServerOptions options) {
  absl::StatusOr<std::pair<std::string, int>> address =
      ParseListenAddress(listen);
  if (!address.ok()) return address.status();
  const auto& [host, port] = *address;
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  if (const int rc =
          getaddrinfo(host.c_str(), absl::StrCat(port).c_str(), &hints, &found);
      rc != 0) {
    return Bad(listen, absl::StrCat("cannot resolve the host (",
                                    gai_strerror(rc), ")"));
  }
  int fd = -1;
  std::string error = "no address";
  for (addrinfo* a = found; a != nullptr && fd < 0; a = a->ai_next) {
    fd = socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) {
      error = std::strerror(errno);
      continue;
    }
    const int one = 1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
    if (bind(fd, a->ai_addr, a->ai_addrlen) != 0 || ::listen(fd, 16) != 0) {
      error = std::strerror(errno);
      close(fd);
      fd = -1;
    }
  }
  freeaddrinfo(found);
  if (fd < 0) {
    return absl::UnavailableError(
        absl::StrCat(kFlag, " '", listen, "': cannot listen (", error, ")"));
  }
  sockaddr_storage bound{};
  socklen_t length = sizeof(bound);
  getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &length);
  const int bound_port =
      bound.ss_family == AF_INET6
          ? ntohs(reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port)
          : ntohs(reinterpret_cast<sockaddr_in*>(&bound)->sin_port);
  const std::string shown =
      host.find(':') != std::string::npos ? absl::StrCat("[", host, "]") : host;
  return std::unique_ptr<HttpServer>(new HttpServer(
      registry, options, fd, bound_port,
      absl::StrCat("http://", shown, ":", bound_port, "/metrics")));
}

HttpServer::HttpServer(const Registry* registry, HttpServerOptions options,
                       int fd, int port, std::string url)
    : registry_(registry),
      options_(options),
      listen_fd_(fd),
      port_(port),
      url_(std::move(url)) {
  if (pipe2(wake_, O_CLOEXEC) != 0) wake_[0] = wake_[1] = -1;
  thread_ = std::thread([this] { Serve(); });
}

HttpServer::~HttpServer() {
  if (wake_[1] >= 0) {
    const char byte = 0;
    (void)!write(wake_[1], &byte, 1);
  }
  thread_.join();
  close(listen_fd_);
  for (int fd : wake_) {
    if (fd >= 0) close(fd);
  }
}

void HttpServer::Serve() {
  for (;;) {
    pollfd p[2] = {{.fd = listen_fd_, .events = POLLIN, .revents = 0},
                   {.fd = wake_[0], .events = POLLIN, .revents = 0}};
    // Without the wake pipe the loop looks for a stop every 100 ms.
    const int n = poll(p, wake_[0] >= 0 ? 2 : 1, wake_[0] >= 0 ? -1 : 100);
    if (n < 0 && errno != EINTR) return;
    if (p[1].revents != 0) return;
    if (n <= 0 || (p[0].revents & POLLIN) == 0) continue;
    const int client =
        accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
    if (client < 0) continue;
    Handle(client);
    // Half-close, then drain what the client still sends (briefly), so
    // that closing does not reset the connection under the answer.
    shutdown(client, SHUT_WR);
    const absl::Time drain_until = absl::Now() + absl::Milliseconds(200);
    char sink[4096];
    for (int i = 0; i < 64; ++i) {
      pollfd d{.fd = client, .events = POLLIN, .revents = 0};
      if (poll(&d, 1, MillisLeft(drain_until)) <= 0) break;
      if (recv(client, sink, sizeof(sink), 0) <= 0) break;
    }
    close(client);
  }
}

void HttpServer::Handle(int client) {
  const absl::Time deadline = absl::Now() + options_.read_timeout;
  std::string request;
  size_t end = std::string::npos;
  while (end == std::string::npos) {
    if (request.size() > options_.max_request_bytes) {
      SendAll(client, TextResponse("431 Request Header Fields Too Large"),
              deadline + absl::Seconds(1));
      return;
    }
    pollfd p{.fd = client, .events = POLLIN, .revents = 0};
    if (poll(&p, 1, MillisLeft(deadline)) <= 0) {
      SendAll(client, TextResponse("408 Request Timeout"),
              absl::Now() + absl::Seconds(1));
      return;
    }
    char buffer[2048];
    const ssize_t n = recv(client, buffer, sizeof(buffer), 0);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    if (n <= 0) return;  // The client left before a whole request.
    request.append(buffer, static_cast<size_t>(n));
    end = request.find("\r\n\r\n");
    if (end == std::string::npos) end = request.find("\n\n");
  }
  const std::string line = request.substr(0, request.find_first_of("\r\n"));
  const std::vector<std::string> words = absl::StrSplit(line, ' ');
  if (words.size() != 3 || !absl::StartsWith(words[2], "HTTP/") ||
      words[1].empty() || words[1][0] != '/') {
    SendAll(client, TextResponse("400 Bad Request"), deadline);
    return;
  }
  const bool head = words[0] == "HEAD";
  if (words[0] != "GET" && !head) {
    SendAll(client, TextResponse("405 Method Not Allowed"), deadline);
    return;
  }
  const std::string path = words[1].substr(0, words[1].find('?'));
  if (path != "/metrics") {
    SendAll(client, TextResponse("404 Not Found"), deadline);
    return;
  }
  SendAll(client,
          Response("200 OK", "text/plain; version=0.0.4; charset=utf-8",
                   registry_->Render(), head),
          deadline);
}

}  // namespace shrinkrl::metrics
