// Server-side call metrics (common/rpc/call_metrics.h) through real gRPC on
// loopback: a learner service behind StartServer with a token, called by
// clients with and without it, and the families a scrape then renders.
#include "common/rpc/call_metrics.h"

#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "common/metrics.h"
#include "common/rpc/rpc.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "learner/rpc/learner_service.h"
#include "proto/learner.grpc.pb.h"
#include "tests/support/mujoco_guard.h"

namespace shrinkrl::rpc {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

constexpr char kStatus[] = "/shrinkrl.proto.Learner/Status";

grpc::Status CallStatus(const std::string& address, const Security& client) {
  auto stub = proto::Learner::NewStub(MakeChannel(address, client));
  grpc::ClientContext context;
  context.set_deadline(Deadline(absl::Seconds(5)));
  proto::LearnerStatusRequest request;
  proto::LearnerStatus reply;
  return stub->Status(&context, request, &reply);
}

TEST(ServerCallMetricsTest, CountsAndTimesEveryCallByMethodAndCode) {
  Security server_side;
  server_side.token = "call-metrics-token";
  LearnerService service(
      *LoadedTask::Load("hopper"),
      {.run_id = "call-metrics-test", .auth_token = server_side.token});
  ServerCallMetrics calls;
  absl::StatusOr<StartedServer> server =
      StartServer("127.0.0.1:0", {&service}, server_side, &calls);
  ASSERT_TRUE(server.ok()) << server.status();
  const std::string address = absl::StrCat("127.0.0.1:", server->port);

  Security with_token;
  with_token.token = server_side.token;
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(CallStatus(address, with_token).ok());
  }
  EXPECT_EQ(CallStatus(address, {}).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(CheckHealth(address, absl::Seconds(5)).ok());
  service.Stop();
  server->server->Shutdown(Deadline(absl::Seconds(1)));
  server->server->Wait();  // Every call's timer has recorded.

  metrics::Registry registry;
  calls.AddTo(&registry);
  const std::string text = registry.Render();
  const std::string status = absl::StrCat("method=\"", kStatus, "\"");
  EXPECT_THAT(text, HasSubstr(absl::StrCat("shrinkrl_rpc_server_handled_total{",
                                           status, ",code=\"OK\"} 3\n")));
  EXPECT_THAT(
      text, HasSubstr(absl::StrCat("shrinkrl_rpc_server_handled_total{", status,
                                   ",code=\"UNAUTHENTICATED\"} 1\n")));
  EXPECT_THAT(text,
              HasSubstr("shrinkrl_rpc_server_handled_total{method=\"/"
                        "grpc.health.v1.Health/Check\",code=\"OK\"} 1\n"));
  EXPECT_THAT(text, HasSubstr(absl::StrCat(
                        "shrinkrl_rpc_server_handling_seconds_count{", status,
                        "} 4\n")));
  EXPECT_THAT(text, HasSubstr(absl::StrCat(
                        "shrinkrl_rpc_server_handling_seconds_bucket{", status,
                        ",le=\"+Inf\"} 4\n")));
}

TEST(ServerCallMetricsTest, MethodsPastTheCapCountAsOther) {
  ServerCallMetrics calls;
  for (int i = 0; i < ServerCallMetrics::kMaxMethods + 5; ++i) {
    calls.Record(absl::StrCat("/peer.Made/Up", i), grpc::StatusCode::OK, 0.5);
  }
  metrics::Registry registry;
  calls.AddTo(&registry);
  const std::string text = registry.Render();
  EXPECT_THAT(text, HasSubstr("{method=\"/peer.Made/Up0\",code=\"OK\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("{method=\"other\",code=\"OK\"} 5\n"));
  EXPECT_THAT(
      text,
      Not(HasSubstr(absl::StrCat("Up", ServerCallMetrics::kMaxMethods, "\""))));
}

}  // namespace
}  // namespace shrinkrl::rpc
