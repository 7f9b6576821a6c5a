// The model server over real gRPC on loopback: ModelService in this process
// (or the real shrinkrl-model-server binary) with RemoteModel as the client.
#include "model_server/rpc/model_service.h"

#include <fcntl.h>
#include <gmock/gmock.h>
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "common/check.h"
#include "common/gaussian_policy.h"
#include "common/normalizer.h"
#include "common/policy_snapshot.h"
#include "common/rpc/rpc.h"
#include "common/wire.h"
#include "learner/rpc/remote_model.h"
#include "model_server/model_server.h"
#include "tests/model_server/test_data.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/oversized.h"
#include "tests/support/run_binary.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

// Small sizes so that a sync training takes a fraction of a second.
ModelServerOptions SmallOptions() {
  ModelServerOptions o;
  o.buffer_capacity = 3000;
  o.train_subset = 1000;
  o.epochs = 2;
  o.batch_size = 128;
  o.model.hidden = {32, 32};
  o.sync_model = true;
  o.seed = 7;
  return o;
}

std::unique_ptr<ModelServer> MakeCore(std::shared_ptr<const LoadedTask> task) {
  auto core = ModelServer::Create(std::move(task), SmallOptions());
  SHRINKRL_CHECK(core.ok(), "cannot create the model server core");
  return *std::move(core);
}

// A ModelService on 127.0.0.1:<free port>; shuts the server down before
// the service goes.
class Served {
 public:
  Served(std::shared_ptr<const LoadedTask> task, const std::string& state_dir,
         const std::string& token = "")
      : service_(std::make_unique<ModelService>(task, MakeCore(task), state_dir,
                                                token)) {
    auto started = rpc::StartServer("127.0.0.1:0", {service_.get()});
    SHRINKRL_CHECK(started.ok(), "cannot start the test server");
    server_ = std::move(started->server);
    address_ = absl::StrCat("127.0.0.1:", started->port);
  }
  ~Served() {
    server_->Shutdown(rpc::Deadline(absl::Seconds(2)));
    server_.reset();
    service_.reset();
  }
  const std::string& address() const { return address_; }
  ModelService& service() { return *service_; }

 private:
  std::unique_ptr<ModelService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::string address_;
};

std::unique_ptr<RemoteModel> Connect(const std::string& address,
                                     const std::string& env = "hopper") {
  auto model = RemoteModel::Create(address, env, absl::Seconds(10));
  SHRINKRL_CHECK(model.ok(), "cannot connect to the test server");
  return *std::move(model);
}

ImagineRequest MakeRequest(const TaskSpec& spec,
                           const std::vector<TrajectoryChunk>& data) {
  GaussianPolicy<float> policy(spec.obs_dim, spec.act_dim);
  RunningNormalizer normalizer(spec.obs_dim);
  Rng rng(77);
  policy.Init(rng);
  policy.log_std().setConstant(-0.5f);
  for (const TrajectoryChunk& c : data) {
    for (int t = 0; t <= c.length(); ++t) {
      normalizer.Update(std::span<const double>(c.state(t), spec.obs_dim));
    }
  }
  ImagineRequest r;
  r.policy = MakeSnapshot(42, policy, normalizer);
  // 100 rollouts: more than one ImaginedChunks message.
  r.num_steps = 3000;
  r.horizon = 30;
  r.seed = 11;
  return r;
}

void ExpectSameChunks(const std::vector<TrajectoryChunk>& a,
                      const std::vector<TrajectoryChunk>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].env_id, b[i].env_id) << "chunk " << i;
    EXPECT_EQ(a[i].actor_id, b[i].actor_id) << "chunk " << i;
    EXPECT_EQ(a[i].env_index, b[i].env_index) << "chunk " << i;
    EXPECT_EQ(a[i].policy_version, b[i].policy_version) << "chunk " << i;
    EXPECT_EQ(a[i].states, b[i].states) << "chunk " << i;
    EXPECT_EQ(a[i].actions, b[i].actions) << "chunk " << i;
    EXPECT_EQ(a[i].log_probs, b[i].log_probs) << "chunk " << i;
    EXPECT_EQ(a[i].rewards, b[i].rewards) << "chunk " << i;
    EXPECT_EQ(a[i].episode_steps, b[i].episode_steps) << "chunk " << i;
    EXPECT_EQ(a[i].terminated, b[i].terminated) << "chunk " << i;
    EXPECT_EQ(a[i].truncated, b[i].truncated) << "chunk " << i;
    EXPECT_EQ(a[i].episode_return, b[i].episode_return) << "chunk " << i;
    EXPECT_EQ(a[i].episode_length, b[i].episode_length) << "chunk " << i;
  }
}

void ExpectSameStatus(const ModelServerStatus& a, const ModelServerStatus& b) {
  EXPECT_EQ(a.has_model, b.has_model);
  EXPECT_EQ(a.model_version, b.model_version);
  EXPECT_EQ(a.train_loss, b.train_loss);
  EXPECT_EQ(a.val_loss, b.val_loss);
  EXPECT_EQ(a.zero_delta_val_loss, b.zero_delta_val_loss);
  EXPECT_EQ(a.buffer_size, b.buffer_size);
  EXPECT_EQ(a.transitions_added, b.transitions_added);
  EXPECT_EQ(a.training_in_flight, b.training_in_flight);
  EXPECT_EQ(a.last_iteration, b.last_iteration);
  EXPECT_EQ(a.trainings_skipped, b.trainings_skipped);
}

proto::Checkpoint WithSnapshotId(const std::string& id) {
  proto::Checkpoint main;
  main.mutable_model_server()->set_snapshot_id(id);
  return main;
}

// A loopback port nothing listens on (bound, then released).
int UnusedPort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr = {};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  SHRINKRL_CHECK(
      bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0,
      "cannot bind a probe socket");
  socklen_t len = sizeof(addr);
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  return ntohs(addr.sin_port);
}

// The names in the folder `dir`.
std::set<std::string> FilesIn(const std::string& dir) {
  std::set<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    names.insert(e.path().filename().string());
  }
  return names;
}

class ModelServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto task = LoadedTask::Load("hopper");
    ASSERT_TRUE(task.ok()) << task.status();
    hopper_ = *task;
    data_ = testing::RandomActionChunks(hopper_, 2000, 5);
    state_dir_ = testing::MakeTempDir("model_service_state");
    ASSERT_FALSE(state_dir_.empty());
  }
  // A server on state_dir_ that adds and snapshots iterations 0..saved-1,
  // then adds `unsaved` more, and stops; its status after the last
  // snapshot.
  ModelServerStatus SnapshottedRun(int saved, int unsaved = 0) {
    Served served(hopper_, state_dir_);
    auto model = Connect(served.address());
    proto::Checkpoint main;
    ModelServerStatus status;
    for (int i = 0; i < saved + unsaved; ++i) {
      EXPECT_TRUE(model->AddIteration(i, {data_[i]}).ok());
      if (i < saved) {
        EXPECT_TRUE(model->Save(i, &main).ok());
      }
      if (i == saved - 1) status = *model->Status();
    }
    return status;
  }

  std::shared_ptr<const LoadedTask> hopper_;
  std::vector<TrajectoryChunk> data_;
  std::string state_dir_;
};

// common/rpc/security.h: with a token, every RPC refuses a call without it
// (or with another) as UNAUTHENTICATED before reading the request: nothing
// is added, trained, snapshotted or restored.
// Checkpoints of commit ccfa45b and before name the model server's state
// in blobs; they read as the typed reference, and the typed one wins.
TEST(ModelServerRefTest, BlobsOfCommitCcfa45bReadAsTheTypedReference) {
  proto::Checkpoint snapshot, silent, none;
  (*snapshot.mutable_blobs())["model_snapshot"] = "model-000007";
  (*silent.mutable_blobs())["no_model_state"] = "1";
  EXPECT_EQ(ModelServerRefOf(snapshot).snapshot_id(), "model-000007");
  EXPECT_TRUE(ModelServerRefOf(silent).not_answering());
  EXPECT_EQ(ModelServerRefOf(none).state_case(),
            proto::ModelServerRef::STATE_NOT_SET);
  snapshot.mutable_model_server()->set_snapshot_id("model-000008");
  EXPECT_EQ(ModelServerRefOf(snapshot).snapshot_id(), "model-000008");
}

TEST_F(ModelServiceTest, CallsWithoutTheTokenAreRefusedAndChangeNothing) {
  const std::string token = "0123456789abcdef-model";
  Served served(hopper_, state_dir_, token);
  const auto* service =
      google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(
          proto::ModelServer::service_full_name());
  ASSERT_NE(service, nullptr);
  ASSERT_EQ(service->method_count(), 5) << "a new RPC needs a case here";
  for (const std::string& other : {std::string(), token + "x"}) {
    SCOPED_TRACE(other.empty() ? "no token" : "wrong token");
    rpc::Security security;
    security.token = other;
    auto stub = proto::ModelServer::NewStub(
        rpc::MakeChannel(served.address(), security));
    const auto call = [](auto rpc) {
      grpc::ClientContext context;
      context.set_deadline(rpc::Deadline(absl::Seconds(5)));
      return rpc(&context).error_code();
    };
    constexpr auto kRefused = grpc::StatusCode::UNAUTHENTICATED;
    proto::AddTransitionsRequest add;
    add.set_iteration(0);
    ToProto(data_[0], add.add_chunks());
    proto::AddTransitionsReply add_reply;
    EXPECT_EQ(call([&](grpc::ClientContext* c) {
                return stub->AddTransitions(c, add, &add_reply);
              }),
              kRefused);
    proto::ModelStatus status;
    EXPECT_EQ(call([&](grpc::ClientContext* c) {
                return stub->Status(c, {}, &status);
              }),
              kRefused);
    proto::SnapshotRequest snapshot;
    snapshot.set_iteration(0);
    proto::SnapshotReply snapshot_reply;
    EXPECT_EQ(call([&](grpc::ClientContext* c) {
                return stub->Snapshot(c, snapshot, &snapshot_reply);
              }),
              kRefused);
    proto::RestoreRequest restore;
    restore.set_id("model-000000");
    proto::RestoreReply restore_reply;
    EXPECT_EQ(call([&](grpc::ClientContext* c) {
                return stub->Restore(c, restore, &restore_reply);
              }),
              kRefused);
    EXPECT_EQ(call([&](grpc::ClientContext* c) {
                auto reader = stub->Imagine(c, proto::ImagineRequest());
                proto::ImaginedChunks chunks;
                while (reader->Read(&chunks)) {
                }
                return reader->Finish();
              }),
              kRefused);
  }
  rpc::Security security;
  security.token = token;
  auto model = RemoteModel::Create(served.address(), "hopper",
                                   absl::Seconds(10), security);
  ASSERT_TRUE(model.ok()) << model.status();
  const auto status = (*model)->Status();
  ASSERT_TRUE(status.ok()) << status.status();
  EXPECT_EQ(status->transitions_added, 0);
  EXPECT_EQ(status->last_iteration, -1);
  EXPECT_TRUE(std::filesystem::is_empty(state_dir_));
  EXPECT_TRUE((*model)->AddIteration(0, data_).ok());
}

// Issue 10, item 4: at most kMaxImagineCalls Imagine calls are in
// progress; a further one is refused at once, the control calls still
// run, and the calls the clients cancel leave (the count returns to 0).
TEST_F(ModelServiceTest, ImagineCallsBeyondTheLimitAreResourceExhausted) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  ASSERT_TRUE(model->AddIteration(0, data_).ok());
  ImagineRequest large = MakeRequest(hopper_->spec(), data_);
  proto::ImagineRequest request;
  request.set_env_id("hopper");
  ToProto(large.policy, request.mutable_policy());
  // 200 000 one-step rollouts (tens of megabytes, however early the
  // policy falls): the replies wait on the stream's flow control for a
  // client that does not read, so the calls stay in progress.
  request.set_num_steps(200'000);
  request.set_horizon(1);
  auto stub = proto::ModelServer::NewStub(rpc::MakeChannel(served.address()));
  const auto in_progress = [&] {
    grpc::ClientContext context;
    context.set_deadline(rpc::Deadline(absl::Seconds(5)));
    proto::ModelStatus status;
    EXPECT_TRUE(stub->Status(&context, {}, &status).ok());
    return status.imagine_in_progress();
  };
  struct Call {
    grpc::ClientContext context;
    std::unique_ptr<grpc::ClientReader<proto::ImaginedChunks>> reader;
  };
  std::vector<std::unique_ptr<Call>> calls;
  for (int i = 0; i < kMaxImagineCalls; ++i) {
    calls.push_back(std::make_unique<Call>());
    calls.back()->context.set_deadline(rpc::Deadline(absl::Seconds(60)));
    calls.back()->reader = stub->Imagine(&calls.back()->context, request);
  }
  for (int i = 0; i < 200 && in_progress() < kMaxImagineCalls; ++i) {
    absl::SleepFor(absl::Milliseconds(20));
  }
  ASSERT_EQ(in_progress(), kMaxImagineCalls);
  {
    grpc::ClientContext context;
    context.set_deadline(rpc::Deadline(absl::Seconds(10)));
    auto reader = stub->Imagine(&context, request);
    proto::ImaginedChunks message;
    EXPECT_FALSE(reader->Read(&message));
    const grpc::Status s = reader->Finish();
    EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
    EXPECT_THAT(s.error_message(),
                ::testing::HasSubstr("4 calls are in progress"));
  }
  EXPECT_TRUE(model->AddIteration(1, {data_[0]}).ok());
  EXPECT_EQ(in_progress(), kMaxImagineCalls);
  for (auto& call : calls) {
    call->context.TryCancel();
    proto::ImaginedChunks message;
    while (call->reader->Read(&message)) {
    }
    EXPECT_FALSE(call->reader->Finish().ok());
  }
  for (int i = 0; i < 1500 && in_progress() > 0; ++i) {
    absl::SleepFor(absl::Milliseconds(20));
  }
  EXPECT_EQ(in_progress(), 0) << "cancelled calls still in progress after 30 s";
}

TEST_F(ModelServiceTest, ImagineBeforeAnyModelIsFailedPrecondition) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  ASSERT_TRUE(model->AddIteration(1, data_).ok());  // Not a training one.
  const auto rollouts = model->Imagine(MakeRequest(hopper_->spec(), data_));
  EXPECT_EQ(rollouts.status().code(), absl::StatusCode::kFailedPrecondition)
      << rollouts.status();
}

TEST_F(ModelServiceTest, ImagineOverTheWireEqualsTheCoresImagine) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  ASSERT_TRUE(model->AddIteration(0, data_).ok());

  auto core = MakeCore(hopper_);
  for (const TrajectoryChunk& c : data_)
    ASSERT_TRUE(core->AddTransitions(c).ok());
  ASSERT_TRUE(core->OnPolicyIteration(0).ok());

  const ImagineRequest request = MakeRequest(hopper_->spec(), data_);
  const auto remote = model->Imagine(request);
  const auto local = core->Imagine(request);
  ASSERT_TRUE(remote.ok()) << remote.status();
  ASSERT_TRUE(local.ok()) << local.status();
  ASSERT_GT(local->size(), static_cast<size_t>(kImaginedChunksPerMessage));
  ExpectSameChunks(*remote, *local);
}

TEST_F(ModelServiceTest, ImagineForAnotherTaskIsInvalidArgument) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  ASSERT_TRUE(model->AddIteration(0, data_).ok());
  proto::ImagineRequest request;
  request.set_env_id("walker2d");
  ToProto(MakeRequest(hopper_->spec(), data_).policy, request.mutable_policy());
  request.set_num_steps(300);
  request.set_horizon(30);
  auto stub = proto::ModelServer::NewStub(rpc::MakeChannel(served.address()));
  grpc::ClientContext context;
  context.set_deadline(rpc::Deadline(absl::Seconds(30)));
  auto reader = stub->Imagine(&context, request);
  proto::ImaginedChunks message;
  EXPECT_FALSE(reader->Read(&message));
  EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(ModelServiceTest, ImagineCancelledMidStreamLeavesTheServerServing) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  ASSERT_TRUE(model->AddIteration(0, data_).ok());
  ImagineRequest large = MakeRequest(hopper_->spec(), data_);
  large.num_steps = 25'000;  // Megabytes: more than the stream's window.
  proto::ImagineRequest request;
  request.set_env_id("hopper");
  ToProto(large.policy, request.mutable_policy());
  request.set_num_steps(large.num_steps);
  request.set_horizon(large.horizon);
  auto stub = proto::ModelServer::NewStub(rpc::MakeChannel(served.address()));
  {
    grpc::ClientContext context;
    context.set_deadline(rpc::Deadline(absl::Seconds(30)));
    auto reader = stub->Imagine(&context, request);
    proto::ImaginedChunks message;
    ASSERT_TRUE(reader->Read(&message));
    context.TryCancel();
    while (reader->Read(&message)) {
    }
    reader->Finish();
  }
  const auto rollouts = model->Imagine(MakeRequest(hopper_->spec(), data_));
  EXPECT_TRUE(rollouts.ok()) << rollouts.status();
}

// The whole core state, to compare before and after a refused call.
proto::Checkpoint CoreState(ModelService& service) {
  proto::Checkpoint c;
  service.core().ToCheckpoint(&c);
  return c;
}

int64_t RefusedCalls(RemoteModel& model) {
  proto::ModelStatus status;
  auto stub = proto::ModelServer::NewStub(rpc::MakeChannel(model.address()));
  grpc::ClientContext context;
  context.set_deadline(rpc::Deadline(absl::Seconds(5)));
  EXPECT_TRUE(stub->Status(&context, {}, &status).ok());
  return status.refused_calls();
}

// A bad AddTransitions: chunks made wrong and the iteration it claims.
struct BadAdd {
  const char* name;
  void (*apply)(std::vector<TrajectoryChunk>&);
  int64_t iteration;
  absl::StatusCode code;
};

void PrintTo(const BadAdd& b, std::ostream* os) { *os << b.name; }

class BadAddTransitionsTest : public ModelServiceTest,
                              public ::testing::WithParamInterface<BadAdd> {};

// Issue 10, "bad input refused, nothing changed": each is answered with its
// documented status, counted in ModelStatus.refused_calls, and leaves the
// whole core state (buffer, models, RNG, counters) as it was.
TEST_P(BadAddTransitionsTest, IsRefusedCountedAndChangesNothing) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  ASSERT_TRUE(model->AddIteration(0, {data_[0]}).ok());
  const proto::Checkpoint before = CoreState(served.service());
  const int64_t refused = RefusedCalls(*model);
  std::vector<TrajectoryChunk> chunks = {data_[1], data_[2]};
  GetParam().apply(chunks);
  const absl::Status s = model->AddIteration(GetParam().iteration, chunks);
  EXPECT_EQ(s.code(), GetParam().code) << s;
  EXPECT_THAT(std::string(s.message()), ::testing::HasSubstr("nothing"));
  EXPECT_EQ(RefusedCalls(*model), refused + 1);
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(
      CoreState(served.service()), before));
  EXPECT_TRUE(model->AddIteration(1, {data_[1]}).ok());  // Still serving.
}

INSTANTIATE_TEST_SUITE_P(
    Kinds, BadAddTransitionsTest,
    ::testing::Values(
        BadAdd{"StateSize", [](auto& c) { c[1].states.pop_back(); }, 1,
               absl::StatusCode::kInvalidArgument},
        BadAdd{"ActionSize", [](auto& c) { c[1].actions.push_back(0.0); }, 1,
               absl::StatusCode::kInvalidArgument},
        BadAdd{"RewardSize", [](auto& c) { c[0].rewards.pop_back(); }, 1,
               absl::StatusCode::kInvalidArgument},
        BadAdd{"NanReward",
               [](auto& c) {
                 c[1].rewards[0] = std::numeric_limits<double>::quiet_NaN();
               },
               1, absl::StatusCode::kInvalidArgument},
        BadAdd{"InfiniteAction",
               [](auto& c) {
                 c[1].actions[2] = std::numeric_limits<double>::infinity();
               },
               1, absl::StatusCode::kInvalidArgument},
        BadAdd{"StateBeyondFloat", [](auto& c) { c[1].states[3] = 1e39; }, 1,
               absl::StatusCode::kInvalidArgument},
        BadAdd{"OtherTask", [](auto& c) { c[1].env_id = "walker2d"; }, 1,
               absl::StatusCode::kInvalidArgument},
        BadAdd{"RepeatedIteration", [](auto&) {}, 0,
               absl::StatusCode::kInvalidArgument},
        BadAdd{"IterationThatJumps", [](auto&) {}, 2,
               absl::StatusCode::kInvalidArgument},
        BadAdd{"NegativeIteration", [](auto&) {}, -1,
               absl::StatusCode::kInvalidArgument},
        BadAdd{"HugeIteration", [](auto&) {},
               std::numeric_limits<int64_t>::max(),
               absl::StatusCode::kInvalidArgument}),
    [](const auto& info) { return std::string(info.param.name); });

// Issue 10, "oversized messages": an AddTransitions 16 bytes under the
// transport's limit reaches the checks (INVALID_ARGUMENT, counted, the
// client's env_id quoted only in part); one a byte over it, from a client
// without a send limit, is RESOURCE_EXHAUSTED from gRPC before the service
// sees it. Neither changes the core state.
TEST_F(ModelServiceTest,
       AddTransitionsJustUnderAndOverTheSizeLimitChangesNothing) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  ASSERT_TRUE(model->AddIteration(0, {data_[0]}).ok());
  const proto::Checkpoint before = CoreState(served.service());
  auto unlimited = proto::ModelServer::NewStub(
      testing::ChannelWithoutSendLimit(served.address()));
  for (const int64_t bytes : {int64_t{rpc::kMaxMessageBytes} - 16,
                              int64_t{rpc::kMaxMessageBytes} + 1}) {
    SCOPED_TRACE(bytes);
    proto::AddTransitionsRequest request;
    request.set_iteration(1);
    ToProto(data_[1], request.add_chunks());
    testing::PadToSize(&request, request.mutable_chunks(0)->mutable_env_id(),
                       bytes);
    const int64_t refused = RefusedCalls(*model);
    grpc::ClientContext context;
    context.set_deadline(rpc::Deadline(absl::Seconds(30)));
    proto::AddTransitionsReply reply;
    const grpc::Status status =
        unlimited->AddTransitions(&context, request, &reply);
    if (bytes < rpc::kMaxMessageBytes) {
      EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
      EXPECT_THAT(status.error_message(),
                  ::testing::HasSubstr(absl::StrCat(
                      "... (", request.chunks(0).env_id().size(), " bytes)")))
          << status.error_message().substr(0, 200);
      EXPECT_LT(status.error_message().size(), 400u);
      EXPECT_EQ(RefusedCalls(*model), refused + 1);
    } else {
      EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
      EXPECT_EQ(RefusedCalls(*model), refused);
    }
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(
        CoreState(served.service()), before));
  }
  EXPECT_TRUE(model->AddIteration(1, {data_[1]}).ok());  // Still serving.
}

// Imagine requests that do not fit the task or exceed the per-request
// bounds are INVALID_ARGUMENT before any work, counted, and change nothing.
TEST_F(ModelServiceTest, BadImagineRequestsAreRefusedCountedAndChangeNothing) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  ASSERT_TRUE(model->AddIteration(0, data_).ok());
  const ImagineRequest good = MakeRequest(hopper_->spec(), data_);
  ASSERT_TRUE(model->Imagine(good).ok());
  const proto::Checkpoint before = CoreState(served.service());
  std::vector<ImagineRequest> bad(6, good);
  bad[0].num_steps = kMaxImagineSteps + 1;
  bad[1].num_steps = 0;
  bad[2].horizon = 0;
  bad[3].horizon = -5;
  bad[4].policy.params.pop_back();  // A parameter short.
  bad[5].policy.params[7] = std::numeric_limits<float>::quiet_NaN();
  for (size_t i = 0; i < bad.size(); ++i) {
    const int64_t refused = RefusedCalls(*model);
    const auto s = model->Imagine(bad[i]);
    EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument)
        << i << ": " << s.status();
    EXPECT_EQ(RefusedCalls(*model), refused + 1) << i;
  }
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(
      CoreState(served.service()), before));
}

TEST_F(ModelServiceTest, RepeatedIterationIsInvalidArgumentAndAddsNothing) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  ASSERT_TRUE(model->AddIteration(3, {data_[0]}).ok());
  const auto before = model->Status();
  ASSERT_TRUE(before.ok()) << before.status();
  const absl::Status s = model->AddIteration(3, {data_[1]});
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  const auto after = model->Status();
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_EQ(after->transitions_added, before->transitions_added);
}

// Issue 10, item 5: a client cannot jump the learner's iteration sequence
// (AddTransitions with 2^63 - 1 used to be accepted, and every real
// iteration after it refused).
TEST_F(ModelServiceTest, IterationThatJumpsIsInvalidArgumentAndAddsNothing) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  ASSERT_TRUE(model->AddIteration(0, {data_[0]}).ok());
  const auto before = model->Status();
  ASSERT_TRUE(before.ok()) << before.status();
  for (const int64_t jump :
       {int64_t{2}, int64_t{999'999}, std::numeric_limits<int64_t>::max()}) {
    const absl::Status s = model->AddIteration(jump, {data_[1]});
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << jump << s;
  }
  const auto after = model->Status();
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_EQ(after->transitions_added, before->transitions_added);
  EXPECT_EQ(after->last_iteration, 0);
  EXPECT_TRUE(model->AddIteration(1, {data_[1]}).ok());
}

// Issue 10, item 5: Snapshot with ids 999 997-999 999 used to prune the
// learner's real snapshots; now only the last added iteration can be
// snapshotted, and a refused Snapshot writes and prunes nothing.
TEST_F(ModelServiceTest, SnapshotOfAnotherIterationIsRefusedAndPrunesNothing) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  proto::Checkpoint main;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(model->AddIteration(i, {data_[i]}).ok());
    ASSERT_TRUE(model->Save(i, &main).ok());
  }
  const std::set<std::string> kept = FilesIn(state_dir_);
  EXPECT_EQ(kept.count("model-000000.ckpt"), 1u);
  for (const int64_t id : {999'997, 999'998, 999'999, 1}) {
    const absl::Status s = model->Save(id, &main);
    EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition) << id << s;
  }
  EXPECT_EQ(FilesIn(state_dir_), kept);
  EXPECT_TRUE(model->Save(2, &main).ok());
}

TEST_F(ModelServiceTest, SnapshotRestoredIntoAFreshServerServesTheSame) {
  const ImagineRequest request = MakeRequest(hopper_->spec(), data_);
  proto::Checkpoint main;
  ModelServerStatus saved_status;
  std::vector<TrajectoryChunk> saved_rollouts;
  {
    Served served(hopper_, state_dir_);
    auto model = Connect(served.address());
    ASSERT_TRUE(model->AddIteration(0, data_).ok());
    ASSERT_TRUE(model->AddIteration(1, {data_[0]}).ok());
    ASSERT_TRUE(model->Save(1, &main).ok());
    EXPECT_EQ(main.model_server().snapshot_id(), "model-000001");
    auto status = model->Status();
    auto rollouts = model->Imagine(request);
    ASSERT_TRUE(status.ok() && rollouts.ok());
    saved_status = *status;
    saved_rollouts = *rollouts;
  }
  // A restarted server on the same host: same state directory, new core.
  Served fresh(hopper_, state_dir_);
  auto model = Connect(fresh.address());
  ASSERT_TRUE(model->Restore(main).ok());
  const auto status = model->Status();
  const auto rollouts = model->Imagine(request);
  ASSERT_TRUE(status.ok()) << status.status();
  ASSERT_TRUE(rollouts.ok()) << rollouts.status();
  ExpectSameStatus(*status, saved_status);
  ExpectSameChunks(*rollouts, saved_rollouts);
}

// Issue 10, item 6: a model server restarted in the middle of a run (same
// --state-dir) serves its newest snapshot's state at once, and the
// learner's next iteration continues from it even if iterations were lost.
TEST_F(ModelServiceTest, RestartedServerRestoresItsNewestSnapshotAndGoesOn) {
  const ModelServerStatus saved = SnapshottedRun(2, 1);
  Served restarted(hopper_, state_dir_);
  const absl::StatusOr<std::string> id = restarted.service().RestoreNewest();
  ASSERT_TRUE(id.ok()) << id.status();
  EXPECT_EQ(*id, "model-000001");
  auto model = Connect(restarted.address());
  const auto status = model->Status();
  ASSERT_TRUE(status.ok()) << status.status();
  ExpectSameStatus(*status, saved);
  EXPECT_TRUE(status->has_model);
  ASSERT_TRUE(model->AddIteration(3, {data_[3]}).ok());
  EXPECT_EQ(model->AddIteration(5, {data_[4]}).code(),
            absl::StatusCode::kInvalidArgument);
  const auto after = model->Status();
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_EQ(after->last_iteration, 3);
  EXPECT_EQ(after->transitions_added,
            saved.transitions_added + data_[3].length());
}

// A new run whose model server was given a used --state-dir is refused at
// its first iteration, before it can prune the old run's snapshots.
TEST_F(ModelServiceTest, NewRunInAUsedStateDirIsRefusedAndPrunesNothing) {
  SnapshottedRun(1);
  const std::set<std::string> kept = FilesIn(state_dir_);
  Served restarted(hopper_, state_dir_);
  ASSERT_TRUE(restarted.service().RestoreNewest().ok());
  auto model = Connect(restarted.address());
  const absl::Status s = model->AddIteration(0, {data_[1]});
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition) << s;
  EXPECT_THAT(std::string(s.message()),
              ::testing::HasSubstr("give a new run an empty --state-dir"));
  proto::Checkpoint main;
  EXPECT_EQ(model->Save(0, &main).code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(FilesIn(state_dir_), kept);
}

// Restarted between the learner's AddTransitions and its Snapshot: the
// state it has is saved under the learner's id, and the sequence goes on
// from that id (also after a Restore of it).
TEST_F(ModelServiceTest, SnapshotAfterARestartTakesTheLearnersIteration) {
  SnapshottedRun(1);
  proto::Checkpoint main;
  {
    Served restarted(hopper_, state_dir_);
    ASSERT_TRUE(restarted.service().RestoreNewest().ok());
    auto model = Connect(restarted.address());
    ASSERT_TRUE(model->Save(4, &main).ok());
    EXPECT_EQ(main.model_server().snapshot_id(), "model-000004");
    EXPECT_EQ(model->AddIteration(6, {data_[1]}).code(),
              absl::StatusCode::kInvalidArgument);
  }
  Served again(hopper_, state_dir_);
  auto model = Connect(again.address());
  ASSERT_TRUE(model->Restore(main).ok());
  EXPECT_TRUE(model->AddIteration(5, {data_[1]}).ok());
}

// Killed after writing a snapshot and before answering it: the learner's
// retry of that Snapshot is answered with the snapshot the restarted
// process restored, nothing is written, and the run goes on.
TEST_F(ModelServiceTest, RetriedSnapshotOfTheRestoredIterationIsAnswered) {
  SnapshottedRun(2);
  const std::string newest = state_dir_ + "/model-000001.ckpt";
  const std::set<std::string> kept = FilesIn(state_dir_);
  const auto written = std::filesystem::last_write_time(newest);
  Served restarted(hopper_, state_dir_);
  ASSERT_TRUE(restarted.service().RestoreNewest().ok());
  auto model = Connect(restarted.address());
  proto::Checkpoint main;
  const absl::Status s = model->Save(1, &main);
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_EQ(main.model_server().snapshot_id(), "model-000001");
  EXPECT_EQ(FilesIn(state_dir_), kept);
  EXPECT_EQ(std::filesystem::last_write_time(newest), written);
  EXPECT_TRUE(model->AddIteration(2, {data_[2]}).ok());
}

TEST_F(ModelServiceTest, RestoreNewestSkipsAnUnreadableNewerSnapshot) {
  SnapshottedRun(2);
  std::filesystem::resize_file(state_dir_ + "/model-000001.ckpt", 100);
  Served restarted(hopper_, state_dir_);
  const absl::StatusOr<std::string> id = restarted.service().RestoreNewest();
  ASSERT_TRUE(id.ok()) << id.status();
  EXPECT_EQ(*id, "model-000000");
}

TEST_F(ModelServiceTest, SnapshotOfAnotherTaskInTheStateDirFailsPrecondition) {
  {
    auto walker = LoadedTask::Load("walker2d");
    ASSERT_TRUE(walker.ok()) << walker.status();
    Served served(*walker, state_dir_);
    auto model = Connect(served.address(), "walker2d");
    proto::Checkpoint main;
    ASSERT_TRUE(model->AddIteration(0, {}).ok());
    ASSERT_TRUE(model->Save(0, &main).ok());
  }
  Served hopper(hopper_, state_dir_);
  const absl::StatusOr<std::string> id = hopper.service().RestoreNewest();
  EXPECT_EQ(id.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(id.status().message()),
              ::testing::HasSubstr("model-000000.ckpt"));
}

TEST_F(ModelServiceTest, RestoreOfAPathIsInvalidArgument) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  const absl::Status s = model->Restore(WithSnapshotId("../x"));
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
}

// Issue 10, item 6: a very long id used to be echoed whole into the status
// and the log.
TEST_F(ModelServiceTest, RestoreOfALongIdQuotesOnlyItsStart) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  const std::string id(1 << 20, 'x');
  const absl::Status s = model->Restore(WithSnapshotId(id));
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_LT(s.message().size(), 300u);
  EXPECT_THAT(std::string(s.message()),
              ::testing::HasSubstr("(1048576 bytes)"));
}

TEST_F(ModelServiceTest, RestoreOfAnUnknownIdIsNotFound) {
  Served served(hopper_, state_dir_);
  auto model = Connect(served.address());
  const absl::Status s = model->Restore(WithSnapshotId("model-000123"));
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound) << s;
}

TEST_F(ModelServiceTest, ConnectingToAServerOfAnotherTaskFailsPrecondition) {
  Served served(hopper_, state_dir_);
  const auto model =
      RemoteModel::Create(served.address(), "walker2d", absl::Seconds(10));
  EXPECT_EQ(model.status().code(), absl::StatusCode::kFailedPrecondition)
      << model.status();
}

TEST(RemoteModelTest, NoServerIsUnavailableNamingTheAddressAndFlag) {
  const std::string address = absl::StrCat("127.0.0.1:", UnusedPort());
  const auto model = RemoteModel::Create(address, "hopper", absl::Seconds(1));
  EXPECT_EQ(model.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(model.status().message().find(address), absl::string_view::npos)
      << model.status();
  EXPECT_NE(model.status().message().find("--model-server"),
            absl::string_view::npos)
      << model.status();
}

TEST(ModelServerBinaryTest, AnswersStatusAndExitsZeroOnSigterm) {
  const std::string dir = testing::MakeTempDir("model_server_binary");
  ASSERT_FALSE(dir.empty());
  const std::string port_file = dir + "/port";
  const std::string binary =
      testing::BinaryDir() + "/deploy/shrinkrl-model-server";
  const std::string log = dir + "/log";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) dup2(fd, STDERR_FILENO);
    const std::string state = dir + "/state";
    execl(binary.c_str(), binary.c_str(), "--env", "hopper", "--listen",
          "127.0.0.1:0", "--port-file", port_file.c_str(), "--state-dir",
          state.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int port = 0;
  for (int i = 0; i < 300 && port == 0; ++i) {  // Up to 30 s.
    const std::string text = testing::ReadTextFile(port_file);
    if (!absl::SimpleAtoi(absl::StripAsciiWhitespace(text), &port)) {
      port = 0;
      absl::SleepFor(absl::Milliseconds(100));
    }
  }
  if (port == 0) kill(pid, SIGKILL);
  ASSERT_NE(port, 0) << "no port file; log:\n" << testing::ReadTextFile(log);

  const auto model = RemoteModel::Create(absl::StrCat("127.0.0.1:", port),
                                         "hopper", absl::Seconds(10));
  ASSERT_TRUE(model.ok()) << model.status();
  const auto status = (*model)->Status();
  ASSERT_TRUE(status.ok()) << status.status();
  EXPECT_FALSE(status->has_model);
  EXPECT_EQ(status->buffer_size, 0);
  EXPECT_EQ(status->last_iteration, -1);

  ASSERT_EQ(kill(pid, SIGTERM), 0);
  int wstatus = 0;
  pid_t done = 0;
  for (int i = 0; i < 100 && done == 0; ++i) {  // Up to 10 s.
    done = waitpid(pid, &wstatus, WNOHANG);
    if (done == 0) absl::SleepFor(absl::Milliseconds(100));
  }
  if (done == 0) {
    kill(pid, SIGKILL);
    waitpid(pid, &wstatus, 0);
  }
  ASSERT_EQ(done, pid) << "still running 10 s after SIGTERM; log:\n"
                       << testing::ReadTextFile(log);
  ASSERT_TRUE(WIFEXITED(wstatus));
  EXPECT_EQ(WEXITSTATUS(wstatus), 0) << testing::ReadTextFile(log);
}

}  // namespace
}  // namespace shrinkrl
