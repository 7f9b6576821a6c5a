// The --metrics-listen HTTP server over a real loopback socket.
#include "common/metrics_http.h"

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/http_client.h"

namespace shrinkrl::metrics {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

using testing::HttpExchange;
using testing::HttpGet;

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
  const std::string answer = HttpGet(port(), "/metrics");
  EXPECT_THAT(answer, StartsWith("HTTP/1.1 200 OK\r\n"));
  EXPECT_THAT(answer, HasSubstr("\r\nContent-Type: text/plain; version=0.0.4"));
  EXPECT_THAT(answer, HasSubstr("\r\nConnection: close\r\n"));
  EXPECT_EQ(testing::HttpBody(answer), registry_.Render());
}

TEST_F(MetricsHttpTest, AnUnknownPathIs404) {
  EXPECT_THAT(HttpGet(port(), "/"), StartsWith("HTTP/1.1 404 Not Found\r\n"));
  EXPECT_THAT(HttpGet(port(), "/metricsx"),
              StartsWith("HTTP/1.1 404 Not Found\r\n"));
}

TEST_F(MetricsHttpTest, AnOversizedRequestIsRefusedAndTheServerGoesOn) {
  const std::string huge = absl::StrCat(
      "GET /metrics HTTP/1.1\r\nX-Filler: ", std::string(64 * 1024, 'a'),
      "\r\n\r\n");
  EXPECT_THAT(HttpExchange(port(), huge), StartsWith("HTTP/1.1 431 "));
  EXPECT_THAT(HttpGet(port(), "/metrics"), StartsWith("HTTP/1.1 200 OK\r\n"));
}

TEST_F(MetricsHttpTest, AMalformedRequestIsRefusedAndTheServerGoesOn) {
  EXPECT_THAT(HttpExchange(port(), "garbage\r\n\r\n"),
              StartsWith("HTTP/1.1 400 Bad Request\r\n"));
  EXPECT_THAT(HttpExchange(port(), "POST /metrics HTTP/1.1\r\n\r\n"),
              StartsWith("HTTP/1.1 405 "));
  EXPECT_THAT(HttpGet(port(), "/metrics"), StartsWith("HTTP/1.1 200 OK\r\n"));
}

TEST_F(MetricsHttpTest, AClientThatSendsNoWholeRequestTimesOut) {
  EXPECT_THAT(HttpExchange(port(), "GET /metrics HTTP/1.1\r\n"),
              StartsWith("HTTP/1.1 408 "));
  EXPECT_THAT(HttpGet(port(), "/metrics"), StartsWith("HTTP/1.1 200 OK\r\n"));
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
