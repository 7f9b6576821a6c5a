// The --metrics-listen HTTP server over a real loopback socket.
#include "common/metrics_http.h"

#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace shrinkrl::metrics {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

// Sends `request` to 127.0.0.1:port and returns all the server answers
// until it closes (10 s at most).
std::string Exchange(int port, const std::string& request) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  timeval timeout{.tv_sec = 10, .tv_usec = 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &timeout, sizeof(timeout));
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string answer;
  if (connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) ==
      0) {
    size_t sent = 0;
    while (sent < request.size()) {
      const ssize_t n =
          send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) break;
      sent += static_cast<size_t>(n);
    }
    char buffer[4096];
    for (ssize_t n; (n = recv(fd, buffer, sizeof(buffer), 0)) > 0;) {
      answer.append(buffer, static_cast<size_t>(n));
    }
  }
  close(fd);
  return answer;
}

std::string Get(int port, const std::string& path) {
  return Exchange(port,
                  absl::StrCat("GET ", path, " HTTP/1.1\r\nHost: x\r\n\r\n"));
}

class MetricsHttpTest : public ::testing::Test {
 protected:
  void SetUp() override {
    registry_.AddGauge("shrinkrl_test_value", "A value.", [] { return 42.0; });
    absl::StatusOr<std::unique_ptr<HttpServer>> server = HttpServer::Start(
        "127.0.0.1:0", &registry_,
        {.max_request_bytes = 1024, .read_timeout = absl::Milliseconds(300)});
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
  }
  int port() const { return server_->port(); }

  Registry registry_;
  std::unique_ptr<HttpServer> server_;
};

TEST_F(MetricsHttpTest, GetMetricsAnswersTheRegistryAsTextFormat004) {
  const std::string answer = Get(port(), "/metrics");
  EXPECT_THAT(answer, StartsWith("HTTP/1.1 200 OK\r\n"));
  EXPECT_THAT(answer, HasSubstr("\r\nContent-Type: text/plain; version=0.0.4"));
  EXPECT_THAT(answer, HasSubstr("\r\nConnection: close\r\n"));
  const size_t body = answer.find("\r\n\r\n");
  ASSERT_NE(body, std::string::npos);
  EXPECT_EQ(answer.substr(body + 4), registry_.Render());
}

TEST_F(MetricsHttpTest, AnUnknownPathIs404) {
  EXPECT_THAT(Get(port(), "/"), StartsWith("HTTP/1.1 404 Not Found\r\n"));
  EXPECT_THAT(Get(port(), "/metricsx"),
              StartsWith("HTTP/1.1 404 Not Found\r\n"));
}

TEST_F(MetricsHttpTest, AnOversizedRequestIsRefusedAndTheServerGoesOn) {
  const std::string huge = absl::StrCat(
      "GET /metrics HTTP/1.1\r\nX-Filler: ", std::string(64 * 1024, 'a'),
      "\r\n\r\n");
  EXPECT_THAT(Exchange(port(), huge), StartsWith("HTTP/1.1 431 "));
  EXPECT_THAT(Get(port(), "/metrics"), StartsWith("HTTP/1.1 200 OK\r\n"));
}

TEST_F(MetricsHttpTest, AMalformedRequestIsRefusedAndTheServerGoesOn) {
  EXPECT_THAT(Exchange(port(), "garbage\r\n\r\n"),
              StartsWith("HTTP/1.1 400 Bad Request\r\n"));
  EXPECT_THAT(Exchange(port(), "POST /metrics HTTP/1.1\r\n\r\n"),
              StartsWith("HTTP/1.1 405 "));
  EXPECT_THAT(Get(port(), "/metrics"), StartsWith("HTTP/1.1 200 OK\r\n"));
}

TEST_F(MetricsHttpTest, AClientThatSendsNoWholeRequestTimesOut) {
  EXPECT_THAT(Exchange(port(), "GET /metrics HTTP/1.1\r\n"),
              StartsWith("HTTP/1.1 408 "));
  EXPECT_THAT(Get(port(), "/metrics"), StartsWith("HTTP/1.1 200 OK\r\n"));
}

TEST_F(MetricsHttpTest, ABusyPortIsAnErrorNamingTheFlagAndAddress) {
  const std::string address = absl::StrCat("127.0.0.1:", port());
  absl::StatusOr<std::unique_ptr<HttpServer>> second =
      HttpServer::Start(address, &registry_);
  ASSERT_FALSE(second.ok());
  EXPECT_THAT(second.status().message(), HasSubstr("--metrics-listen"));
  EXPECT_THAT(second.status().message(), HasSubstr(address));
}

TEST(ParseListenAddressTest, TheHostDefaultsToLoopback) {
  using Address = std::pair<std::string, int>;
  EXPECT_EQ(*ParseListenAddress("9100"), Address("127.0.0.1", 9100));
  EXPECT_EQ(*ParseListenAddress(":9100"), Address("127.0.0.1", 9100));
  EXPECT_EQ(*ParseListenAddress("0.0.0.0:9100"), Address("0.0.0.0", 9100));
  EXPECT_EQ(*ParseListenAddress("[::1]:0"), Address("::1", 0));
}

TEST(ParseListenAddressTest, ABadPortNamesTheFlag) {
  const absl::StatusOr<std::pair<std::string, int>> parsed =
      ParseListenAddress("localhost:http");
  ASSERT_FALSE(parsed.ok());
  EXPECT_THAT(parsed.status().message(), HasSubstr("--metrics-listen"));
}

}  // namespace
}  // namespace shrinkrl::metrics
