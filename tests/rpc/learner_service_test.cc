// The Learner service through real gRPC on loopback: stream order, chunk
// validation (a bad chunk is rejected and leaves the batch untouched),
// stale chunks, the policy-lag window, flow-control grants, and more
// subscribers at once than any thread pool would hold, 32 actors' streams
// under load.
#include "learner/rpc/learner_service.h"

#include <algorithm>
#include <fstream>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "actor/actor_core.h"
#include "common/rpc/rpc.h"
#include "common/wire.h"
#include "gmock/gmock.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "gtest/gtest.h"
#include "learner/learner.h"
#include "proto/learner.grpc.pb.h"
#include "tests/support/oversized.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;

class LearnerServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    task_ = *LoadedTask::Load("hopper");
    learner_ = *Learner::Create(TrainConfig{}, task_);
  }

  void TearDown() override {
    if (server_.server != nullptr) {
      service_->Stop();
      server_.server->Shutdown(rpc::Deadline(absl::Seconds(5)));
    }
    joined_.clear();
  }

  // `token`: the one every call must carry (stub_ sends it).
  void Start(int batch_steps, int max_policy_lag = 0, int min_actors = 0,
             const std::string& token = "", int64_t max_open_steps = 0,
             absl::Duration grant_timeout = absl::Seconds(60)) {
    service_ = std::make_unique<LearnerService>(
        task_, LearnerServiceOptions{.run_id = "test-run",
                                     .batch_steps = batch_steps,
                                     .max_policy_lag = max_policy_lag,
                                     .min_actors = min_actors,
                                     .grant_timeout = grant_timeout,
                                     .max_open_steps = max_open_steps,
                                     .auth_token = token});
    absl::StatusOr<rpc::StartedServer> started =
        rpc::StartServer("127.0.0.1:0", {service_.get()});
    ASSERT_TRUE(started.ok()) << started.status();
    server_ = std::move(*started);
    stub_ = StubWithToken(token);
  }

  std::unique_ptr<proto::Learner::Stub> StubWithToken(
      const std::string& token) const {
    rpc::Security security;
    security.token = token;
    return proto::Learner::NewStub(
        rpc::MakeChannel(absl::StrCat("127.0.0.1:", server_.port), security));
  }

  PolicySnapshot Snapshot(int64_t version) const {
    PolicySnapshot s = learner_->Snapshot();
    s.version = version;
    return s;
  }

  // Collect for `version` on another thread (it blocks until the batch).
  std::future<absl::StatusOr<CollectedBatch>> CollectAsync(int64_t version) {
    auto future = std::async(std::launch::async, [this, version] {
      return service_->Collect(Snapshot(version));
    });
    // Until the version is published.
    Eventually([&](const auto& s) { return s.version() >= version; });
    return future;
  }

  // Real chunks of `actor_id` acting with `version`, about `steps` steps.
  std::vector<TrajectoryChunk> Chunks(int actor_id, int64_t version,
                                      int steps) {
    ActorCore core(task_, ActorOptions{.actor_id = actor_id, .seed = 3});
    EXPECT_TRUE(core.SetPolicy(Snapshot(version)).ok());
    return core.Collect(steps);
  }

  proto::PushRequest Header(int actor_id,
                            const std::string& run_id = "test-run") const {
    proto::PushRequest r;
    r.mutable_header()->set_actor_id(actor_id);
    r.mutable_header()->set_env_id("hopper");
    r.mutable_header()->set_spec_hash(task_->spec_hash());
    r.mutable_header()->set_run_id(run_id);
    return r;
  }

  static proto::PushRequest ChunkMessage(const TrajectoryChunk& c) {
    proto::PushRequest r;
    ToProto(c, r.mutable_chunk());
    return r;
  }

  // One PushTrajectories stream with `messages`; its final status (and
  // its summary in last_summary_).
  // Through `stub` when given.
  grpc::Status Push(const std::vector<proto::PushRequest>& messages,
                    proto::Learner::Stub* stub = nullptr) {
    grpc::ClientContext context;
    context.set_deadline(rpc::Deadline(absl::Seconds(10)));
    proto::PushSummary& summary = last_summary_;
    summary.Clear();
    auto writer = (stub != nullptr ? stub : stub_.get())
                      ->PushTrajectories(&context, &summary);
    for (const proto::PushRequest& m : messages) {
      if (!writer->Write(m)) break;
    }
    writer->WritesDone();
    return writer->Finish();
  }

  // Pushes `chunks` as `actor_id`, which first Join()s unless the test
  // subscribed it itself.
  grpc::Status PushChunks(int actor_id,
                          const std::vector<TrajectoryChunk>& chunks,
                          proto::Learner::Stub* stub = nullptr) {
    if (!Subscribed(actor_id)) Join(actor_id);
    std::vector<proto::PushRequest> messages = {Header(actor_id)};
    for (const TrajectoryChunk& c : chunks) messages.push_back(ChunkMessage(c));
    return Push(messages, stub);
  }

  // A push stream left open: its header and `first` are written.
  struct OpenPush {
    grpc::ClientContext context;
    proto::PushSummary summary;
    std::unique_ptr<grpc::ClientWriter<proto::PushRequest>> writer;
  };
  std::unique_ptr<OpenPush> PushAndHold(int actor_id,
                                        const TrajectoryChunk& first) {
    auto open = std::make_unique<OpenPush>();
    open->context.set_deadline(rpc::Deadline(absl::Seconds(10)));
    open->writer = stub_->PushTrajectories(&open->context, &open->summary);
    EXPECT_TRUE(open->writer->Write(Header(actor_id)));
    EXPECT_TRUE(open->writer->Write(ChunkMessage(first)));
    return open;
  }

  // Polls Status() until `done` holds of it (at most `within`); true if it
  // did.
  bool Eventually(const std::function<bool(const proto::LearnerStatus&)>& done,
                  absl::Duration within = absl::Seconds(3)) {
    const absl::Time until = absl::Now() + within;
    while (absl::Now() < until) {
      if (done(Status())) return true;
      absl::SleepFor(absl::Milliseconds(10));
    }
    return done(Status());
  }

  proto::LearnerStatus Status() {
    grpc::ClientContext context;
    context.set_deadline(rpc::Deadline(absl::Seconds(5)));
    proto::LearnerStatus status;
    EXPECT_TRUE(stub_->Status(&context, {}, &status).ok());
    return status;
  }

  struct Subscription {
    ~Subscription() {
      if (finished) return;
      context.TryCancel();
      proto::PolicyUpdate ignored;
      while (reader->Read(&ignored)) {
      }
      reader->Finish().IgnoreError();
    }
    grpc::Status Finish() {
      finished = true;
      return reader->Finish();
    }
    bool finished = false;
    grpc::ClientContext context;
    std::unique_ptr<grpc::ClientReader<proto::PolicyUpdate>> reader;
  };
  std::unique_ptr<Subscription> Subscribe(
      int actor_id, const std::string& env = "hopper",
      proto::Learner::Stub* stub = nullptr,
      absl::Duration deadline = absl::Seconds(30)) {
    auto s = std::make_unique<Subscription>();
    s->context.set_deadline(rpc::Deadline(deadline));
    proto::SubscribeRequest request;
    request.set_actor_id(actor_id);
    request.set_env_id(env);
    request.set_spec_hash(task_->spec_hash());
    s->reader =
        (stub != nullptr ? stub : stub_.get())->Subscribe(&s->context, request);
    absl::MutexLock lock(&subscribed_mu_);
    subscribed_.insert(actor_id);
    return s;
  }

  bool Subscribed(int actor_id) {
    absl::MutexLock lock(&subscribed_mu_);
    return subscribed_.contains(actor_id);
  }

  // Subscribes `actor_id` for the rest of the test (a push stream belongs
  // to a subscription), reading its updates on a thread of its own, and
  // waits until the learner counts it.
  void Join(int actor_id) {
    const int before = Status().actors();
    auto joined = std::make_unique<Joined>();
    joined->subscription = Subscribe(actor_id);
    joined->reader = std::thread([s = joined->subscription.get()] {
      proto::PolicyUpdate ignored;
      while (s->reader->Read(&ignored)) {
      }
    });
    joined_.push_back(std::move(joined));
    ASSERT_TRUE(Eventually([&](const auto& s) { return s.actors() > before; }))
        << "actor " << actor_id;
  }

  // A subscription of Join(), cancelled and drained when the test ends.
  struct Joined {
    ~Joined() {
      subscription->context.TryCancel();
      reader.join();
    }
    std::unique_ptr<Subscription> subscription;
    std::thread reader;
  };

  int64_t Steps(const std::vector<TrajectoryChunk>& chunks) {
    int64_t n = 0;
    for (const TrajectoryChunk& c : chunks) n += c.length();
    return n;
  }

  std::shared_ptr<const LoadedTask> task_;
  std::unique_ptr<Learner> learner_;
  std::unique_ptr<LearnerService> service_;
  rpc::StartedServer server_;
  std::unique_ptr<proto::Learner::Stub> stub_;
  proto::PushSummary last_summary_;
  absl::Mutex subscribed_mu_;  // Subscribe runs on the load test's threads.
  std::set<int> subscribed_ ABSL_GUARDED_BY(subscribed_mu_);  // In any way.
  std::vector<std::unique_ptr<Joined>> joined_;
};

// common/rpc/security.h: with a token, every RPC of the service refuses a
// call without it (or with another) as UNAUTHENTICATED before it reads the
// request, so the open batch, the counters and the subscribers stay as they
// were; the same chunks with the token are then accepted.
TEST_F(LearnerServiceTest, CallsWithoutTheTokenAreRefusedAndChangeNothing) {
  const std::string token = "0123456789abcdef-learner";
  Start(400, 0, 0, token);
  const auto* service =
      google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(
          proto::Learner::service_full_name());
  ASSERT_NE(service, nullptr);
  ASSERT_EQ(service->method_count(), 3) << "a new RPC needs a case here";
  auto future = CollectAsync(0);
  const std::vector<TrajectoryChunk> chunks = Chunks(0, 0, 400);
  for (const std::string& other : {std::string(), token + "x"}) {
    SCOPED_TRACE(other.empty() ? "no token" : "wrong token");
    std::unique_ptr<proto::Learner::Stub> stranger = StubWithToken(other);
    EXPECT_EQ(
        Push({Header(0), ChunkMessage(chunks[0])}, stranger.get()).error_code(),
        grpc::StatusCode::UNAUTHENTICATED);
    std::unique_ptr<Subscription> s = Subscribe(0, "hopper", stranger.get());
    proto::PolicyUpdate update;
    EXPECT_FALSE(s->reader->Read(&update));
    EXPECT_EQ(s->Finish().error_code(), grpc::StatusCode::UNAUTHENTICATED);
    grpc::ClientContext context;
    context.set_deadline(rpc::Deadline(absl::Seconds(5)));
    proto::LearnerStatus ignored;
    EXPECT_EQ(stranger->Status(&context, {}, &ignored).error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
  }
  const proto::LearnerStatus before = Status();
  EXPECT_EQ(before.batch_steps(), 0);
  EXPECT_EQ(before.accepted_chunks(), 0);
  EXPECT_EQ(before.rejected_chunks(), 0);
  EXPECT_EQ(before.actors(), 0);
  EXPECT_EQ(before.refused_calls(), 6);  // Three calls, twice.

  Join(0);  // The stranger's Subscribe(0) was refused.
  ASSERT_TRUE(PushChunks(0, chunks).ok());
  absl::StatusOr<CollectedBatch> batch = future.get();
  ASSERT_TRUE(batch.ok()) << batch.status();
  EXPECT_EQ(batch->chunks.size(), chunks.size());
}

TEST_F(LearnerServiceTest, ChunkBeforeHeaderIsFailedPrecondition) {
  Start(100);
  auto batch = CollectAsync(0);
  const std::vector<TrajectoryChunk> chunks = Chunks(0, 0, 10);
  const grpc::Status status = Push({ChunkMessage(chunks[0])});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(status.error_message(), HasSubstr("StreamHeader"));
  EXPECT_EQ(Status().batch_steps(), 0);
  EXPECT_EQ(Status().refused_calls(), 1);
  ASSERT_TRUE(PushChunks(0, Chunks(0, 0, 100)).ok());
  EXPECT_TRUE(batch.get().ok());
}

// Issue 10, "two headers": the second ends the stream, counted as refused;
// the chunk before it stays in the batch.
TEST_F(LearnerServiceTest, SecondHeaderIsInvalidArgument) {
  Start(200);
  auto batch = CollectAsync(0);
  const std::vector<TrajectoryChunk> chunks = Chunks(0, 0, 200);
  Join(0);
  const grpc::Status status =
      Push({Header(0), ChunkMessage(chunks[0]), Header(0)});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("a second StreamHeader"));
  const proto::LearnerStatus after = Status();
  EXPECT_EQ(after.refused_calls(), 1);
  EXPECT_EQ(after.accepted_chunks(), 1);
  EXPECT_EQ(after.rejected_chunks(), 0);
  EXPECT_EQ(after.batch_steps(), chunks[0].length());
  ASSERT_TRUE(
      PushChunks(0, std::vector(chunks.begin() + 1, chunks.end())).ok());
  EXPECT_TRUE(batch.get().ok());
}

TEST_F(LearnerServiceTest, HeaderOfAnotherSpecIsInvalidArgument) {
  Start(100);
  proto::PushRequest header = Header(0);
  header.mutable_header()->set_spec_hash(task_->spec_hash() + 1);
  const grpc::Status status = Push({header});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("spec hash"));
  EXPECT_EQ(Status().refused_calls(), 1);
}

TEST_F(LearnerServiceTest, SubscribeForAnotherTaskIsInvalidArgument) {
  Start(100);
  auto s = Subscribe(0, "walker2d");
  proto::PolicyUpdate update;
  EXPECT_FALSE(s->reader->Read(&update));
  const grpc::Status status = s->Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("hopper"));
  EXPECT_EQ(Status().refused_calls(), 1);
}

struct Malformation {
  const char* name;
  void (*apply)(TrajectoryChunk&);
  const char* message;  // Part of the error the learner must give.
};

void PrintTo(const Malformation& m, std::ostream* os) { *os << m.name; }

class MalformedChunkTest : public LearnerServiceTest,
                           public ::testing::WithParamInterface<Malformation> {
};

TEST_P(MalformedChunkTest, IsRejectedAndLeavesTheBatchUntouched) {
  Start(400);
  auto batch = CollectAsync(0);
  const std::vector<TrajectoryChunk> chunks = Chunks(0, 0, 400);
  ASSERT_GT(chunks.size(), 1u);
  ASSERT_TRUE(PushChunks(0, {chunks[0]}).ok());
  const proto::LearnerStatus before = Status();
  TrajectoryChunk bad = chunks[1];
  GetParam().apply(bad);
  const grpc::Status status = PushChunks(0, {bad});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr(GetParam().message));
  const proto::LearnerStatus after = Status();
  EXPECT_EQ(after.rejected_chunks(), before.rejected_chunks() + 1);
  EXPECT_EQ(after.refused_calls(), 0);  // A chunk error is a rejection.
  EXPECT_EQ(after.batch_steps(), before.batch_steps());
  EXPECT_EQ(after.accepted_chunks(), before.accepted_chunks());
  // The batch closes with exactly the good chunks.
  const std::vector<TrajectoryChunk> rest(chunks.begin() + 1, chunks.end());
  ASSERT_TRUE(PushChunks(0, rest).ok());
  absl::StatusOr<CollectedBatch> got = batch.get();
  ASSERT_TRUE(got.ok());
  // Byte for byte the good chunks, in the order sent.
  ASSERT_EQ(got->chunks.size(), chunks.size());
  for (size_t i = 0; i < chunks.size(); ++i) {
    EXPECT_EQ(got->chunks[i].states, chunks[i].states) << i;
    EXPECT_EQ(got->chunks[i].actions, chunks[i].actions) << i;
    EXPECT_EQ(got->chunks[i].log_probs, chunks[i].log_probs) << i;
    EXPECT_EQ(got->chunks[i].rewards, chunks[i].rewards) << i;
    EXPECT_EQ(got->chunks[i].episode_steps, chunks[i].episode_steps) << i;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Kinds, MalformedChunkTest,
    ::testing::Values(
        Malformation{"StateSize",
                     [](TrajectoryChunk& c) { c.states.pop_back(); }, "states"},
        Malformation{"NonFiniteReward",
                     [](TrajectoryChunk& c) { c.rewards[0] = NAN; }, "rewards"},
        // Finite as a double, infinite as the float the networks use.
        Malformation{"StateBeyondFloat",
                     [](TrajectoryChunk& c) { c.states[3] = 1e39; },
                     "'states' holds 1e+39 at index 3, not a finite "
                     "single-precision number"},
        Malformation{"OtherEnv",
                     [](TrajectoryChunk& c) { c.env_id = "walker2d"; },
                     "env_id"},
        Malformation{"FutureVersion",
                     [](TrajectoryChunk& c) { c.policy_version = 7; },
                     "never published"},
        Malformation{"OtherActor", [](TrajectoryChunk& c) { c.actor_id = 5; },
                     "actor_id"}),
    [](const auto& info) { return std::string(info.param.name); });

// Issue 10, item 4: what waits for a batch is bounded. With a policy lag,
// chunks arriving between batches are kept for the next one, up to
// max_open_steps; the chunk past it ends its stream RESOURCE_EXHAUSTED.
TEST_F(LearnerServiceTest, ChunkPastTheOpenBatchBoundIsResourceExhausted) {
  Start(100, 1, 0, "", 250);
  auto first = CollectAsync(0);
  ASSERT_TRUE(PushChunks(0, Chunks(0, 0, 100)).ok());
  ASSERT_TRUE(first.get().ok());
  ASSERT_TRUE(PushChunks(0, Chunks(0, 0, 200)).ok());
  EXPECT_EQ(Status().batch_steps(), 200);
  // Chunks end at episode ends: those that still fit are admitted.
  const std::vector<TrajectoryChunk> more = Chunks(0, 0, 100);
  int64_t fits = 200;
  for (const TrajectoryChunk& c : more) {
    if (fits + c.length() > 250) break;
    fits += c.length();
  }
  const grpc::Status refused = PushChunks(0, more);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(refused.error_message(),
              ::testing::HasSubstr("its bound of 250 steps"));
  const proto::LearnerStatus after = Status();
  EXPECT_EQ(after.batch_steps(), fits);
  EXPECT_EQ(after.rejected_chunks(), 1);
}

TEST_F(LearnerServiceTest, StaleChunkIsCountedNotUsed) {
  Start(200);
  auto first = CollectAsync(0);
  const std::vector<TrajectoryChunk> old = Chunks(0, 0, 200);
  ASSERT_TRUE(PushChunks(0, old).ok());
  ASSERT_TRUE(first.get().ok());
  auto second = CollectAsync(1);
  ASSERT_TRUE(PushChunks(0, {old[0]}).ok());  // Version 0 again.
  EXPECT_EQ(last_summary_.stale_chunks(), 1);
  EXPECT_EQ(last_summary_.accepted_chunks(), 0);
  EXPECT_EQ(Status().stale_chunks(), 1);
  EXPECT_EQ(Status().batch_steps(), 0);
  const std::vector<TrajectoryChunk> fresh = Chunks(0, 1, 200);
  ASSERT_TRUE(PushChunks(0, fresh).ok());
  absl::StatusOr<CollectedBatch> batch = second.get();
  ASSERT_TRUE(batch.ok());
  EXPECT_EQ(batch->stale_steps, old[0].length());
  for (const TrajectoryChunk& c : batch->chunks) {
    EXPECT_EQ(c.policy_version, 1);
  }
}

// Issue 10, item 6: a chunk that arrives after its version's batch closed
// (no lag) is counted once, as stale; it used to be counted accepted, then
// stale again when the next version was published.
TEST_F(LearnerServiceTest, LateChunkOfAClosedBatchIsCountedStaleOnce) {
  Start(200);
  auto first = CollectAsync(0);
  const std::vector<TrajectoryChunk> chunks = Chunks(0, 0, 300);
  std::vector<TrajectoryChunk> head, late;
  int64_t steps = 0;
  for (const TrajectoryChunk& c : chunks) {
    (steps < 200 ? head : late).push_back(c);
    steps += c.length();
  }
  ASSERT_FALSE(late.empty());
  ASSERT_TRUE(PushChunks(0, head).ok());
  ASSERT_TRUE(first.get().ok());
  const proto::LearnerStatus closed = Status();
  ASSERT_TRUE(PushChunks(0, {late[0]}).ok());
  EXPECT_EQ(last_summary_.accepted_chunks(), 0);
  EXPECT_EQ(last_summary_.stale_chunks(), 1);
  EXPECT_EQ(Status().accepted_chunks(), closed.accepted_chunks());
  EXPECT_EQ(Status().stale_chunks(), closed.stale_chunks() + 1);
  auto second = CollectAsync(1);
  ASSERT_TRUE(PushChunks(0, Chunks(0, 1, 200)).ok());
  absl::StatusOr<CollectedBatch> batch = second.get();
  ASSERT_TRUE(batch.ok());
  EXPECT_EQ(Status().stale_chunks(), closed.stale_chunks() + 1);
  EXPECT_EQ(batch->stale_steps, late[0].length());
}

// Issue 10, item 6: gRPC's default SO_REUSEPORT let a second learner listen
// on the first one's port and split its connections.
TEST_F(LearnerServiceTest, SecondServerOnABusyPortFailsToStart) {
  Start(100);
  LearnerService other(task_, LearnerServiceOptions{.run_id = "other"});
  const absl::StatusOr<rpc::StartedServer> second =
      rpc::StartServer(absl::StrCat("127.0.0.1:", server_.port), {&other});
  EXPECT_FALSE(second.ok());
  EXPECT_THAT(second.status().message(), HasSubstr("cannot listen there"));
}

// Issue 10, item 6: a push stream belongs to a subscription. An id that
// never subscribed is refused at the header, before any chunk counts.
TEST_F(LearnerServiceTest, PushOfAnIdThatIsNotSubscribedIsFailedPrecondition) {
  Start(100);
  auto batch = CollectAsync(0);
  const std::vector<TrajectoryChunk> chunks = Chunks(3, 0, 100);
  const grpc::Status status = Push({Header(3), ChunkMessage(chunks[0])});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(status.error_message(),
              HasSubstr("actor id 3 is not subscribed"));
  const proto::LearnerStatus after = Status();
  EXPECT_EQ(after.batch_steps(), 0);
  EXPECT_EQ(
      after.accepted_chunks() + after.rejected_chunks() + after.stale_chunks(),
      0);
  EXPECT_EQ(after.refused_calls(), 1);
  ASSERT_TRUE(PushChunks(3, chunks).ok());  // Subscribed first, it counts.
  ASSERT_TRUE(batch.get().ok());
}

// A push stream open for a subscription: one at a time (it used to take a
// second stream with the same id, so two pushers shared one grant).
TEST_F(LearnerServiceTest, SecondPushStreamOfOneSubscriptionIsAlreadyExists) {
  Start(200);
  auto batch = CollectAsync(0);
  const std::vector<TrajectoryChunk> chunks = Chunks(0, 0, 200);
  ASSERT_GT(chunks.size(), 1u);
  Join(0);
  std::unique_ptr<OpenPush> first = PushAndHold(0, chunks[0]);
  ASSERT_TRUE(
      Eventually([](const auto& s) { return s.accepted_chunks() == 1; }));
  const grpc::Status second = Push({Header(0), ChunkMessage(chunks[1])});
  EXPECT_EQ(second.error_code(), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_THAT(second.error_message(), HasSubstr("already has a push stream"));
  EXPECT_EQ(Status().refused_calls(), 1);
  EXPECT_EQ(Status().accepted_chunks(), 1);
  EXPECT_EQ(Status().batch_steps(), chunks[0].length());
  first->writer->WritesDone();
  ASSERT_TRUE(first->writer->Finish().ok());
  // Once the first has ended, the subscription takes a new push stream.
  ASSERT_TRUE(
      PushChunks(0, std::vector(chunks.begin() + 1, chunks.end())).ok());
  absl::StatusOr<CollectedBatch> got = batch.get();
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(Steps(got->chunks), Steps(chunks));
}

// When the subscription ends, its grant is handed on: a chunk still pushed
// on the stream bound to it is counted stale ("unsubscribed"), not added,
// and the stream ends; a new subscription pushes again.
TEST_F(LearnerServiceTest,
       ChunkAfterItsSubscriptionEndedIsStaleAndEndsTheStream) {
  Start(1000, 0, 1);
  auto subscription = Subscribe(0);
  auto batch = CollectAsync(0);
  const std::vector<TrajectoryChunk> chunks = Chunks(0, 0, 1000);
  ASSERT_GT(chunks.size(), 1u);
  std::unique_ptr<OpenPush> open = PushAndHold(0, chunks[0]);
  ASSERT_TRUE(
      Eventually([](const auto& s) { return s.accepted_chunks() == 1; }));
  subscription.reset();  // Cancels the subscription.
  ASSERT_TRUE(Eventually([](const auto& s) { return s.actors() == 0; }));
  open->writer->Write(ChunkMessage(chunks[1]));
  open->writer->WritesDone();
  const grpc::Status ended = open->writer->Finish();
  EXPECT_EQ(ended.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(ended.error_message(), HasSubstr("has ended"));
  const LearnerService::Counters counters = service_->counters();
  EXPECT_EQ(counters.stale_by_reason,
            (std::map<std::string, int64_t>{{"unsubscribed", 1}}));
  EXPECT_EQ(counters.status.stale_steps(), chunks[1].length());
  EXPECT_EQ(counters.status.batch_steps(), chunks[0].length());
  EXPECT_EQ(counters.status.accepted_chunks(), 1);
  auto again = Subscribe(0);
  Eventually([](const auto& s) { return s.actors() >= 1; });
  ASSERT_TRUE(
      PushChunks(0, std::vector(chunks.begin() + 1, chunks.end())).ok());
  absl::StatusOr<CollectedBatch> got = batch.get();
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(Steps(got->chunks), Steps(chunks));
}

// Issue 10, "oversized messages": a chunk message 16 bytes under the
// transport's limit reaches the checks and is rejected, counted, quoted
// only in part; one a byte over it (from a client without a send limit) is
// refused by gRPC before the service sees it. Neither changes the batch.
TEST_F(LearnerServiceTest, MessagesJustUnderAndOverTheSizeLimitChangeNothing) {
  Start(100);
  auto batch = CollectAsync(0);
  const std::vector<TrajectoryChunk> chunks = Chunks(0, 0, 100);
  Join(0);
  auto unlimited = proto::Learner::NewStub(testing::ChannelWithoutSendLimit(
      absl::StrCat("127.0.0.1:", server_.port)));
  for (const int64_t bytes : {int64_t{rpc::kMaxMessageBytes} - 16,
                              int64_t{rpc::kMaxMessageBytes} + 1}) {
    SCOPED_TRACE(bytes);
    proto::PushRequest big = ChunkMessage(chunks[0]);
    testing::PadToSize(&big, big.mutable_chunk()->mutable_env_id(), bytes);
    const proto::LearnerStatus before = Status();
    const grpc::Status status = Push({Header(0), big}, unlimited.get());
    const proto::LearnerStatus after = Status();
    if (bytes < rpc::kMaxMessageBytes) {
      EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
      EXPECT_THAT(status.error_message(),
                  HasSubstr(absl::StrCat("... (", big.chunk().env_id().size(),
                                         " bytes)")))
          << status.error_message().substr(0, 200);
      EXPECT_LT(status.error_message().size(), 400u);
      EXPECT_EQ(after.rejected_chunks(), before.rejected_chunks() + 1);
    } else {
      EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
      EXPECT_EQ(after.rejected_chunks(), before.rejected_chunks());
    }
    EXPECT_EQ(after.batch_steps(), 0);
    EXPECT_EQ(after.accepted_chunks(), 0);
  }
  ASSERT_TRUE(PushChunks(0, chunks).ok());
  absl::StatusOr<CollectedBatch> got = batch.get();
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(Steps(got->chunks), Steps(chunks));
}

TEST_F(LearnerServiceTest, PolicyLagAdmitsOlderVersions) {
  Start(200, 1);
  auto first = CollectAsync(0);
  ASSERT_TRUE(PushChunks(0, Chunks(0, 0, 200)).ok());
  ASSERT_TRUE(first.get().ok());
  auto second = CollectAsync(1);
  ASSERT_TRUE(PushChunks(0, Chunks(0, 0, 100)).ok());  // One version old.
  ASSERT_TRUE(PushChunks(1, Chunks(1, 1, 100)).ok());
  absl::StatusOr<CollectedBatch> batch = second.get();
  ASSERT_TRUE(batch.ok());
  EXPECT_EQ(batch->max_lag, 1);
  EXPECT_DOUBLE_EQ(batch->mean_lag, 0.5);
  EXPECT_EQ(batch->stale_steps, 0);
}

TEST_F(LearnerServiceTest, BatchIsOrderedByActor) {
  Start(200, 0, 2);  // Each actor is granted 100 steps.
  Join(1);
  Join(0);
  auto batch = CollectAsync(0);
  ASSERT_TRUE(PushChunks(1, Chunks(1, 0, 100)).ok());
  ASSERT_TRUE(PushChunks(0, Chunks(0, 0, 100)).ok());
  absl::StatusOr<CollectedBatch> got = batch.get();
  ASSERT_TRUE(got.ok());
  const std::vector<TrajectoryChunk> want0 = Chunks(0, 0, 100);
  ASSERT_GT(got->chunks.size(), want0.size());
  for (size_t i = 0; i < want0.size(); ++i) {
    EXPECT_EQ(got->chunks[i].actor_id, 0);
    EXPECT_EQ(got->chunks[i].rewards, want0[i].rewards);
  }
}

TEST_F(LearnerServiceTest, GrantsSplitTheBatchAndMoveWhenAnActorLeaves) {
  Start(1000, 0, 2);
  auto a = Subscribe(0);
  auto b = Subscribe(1);
  Eventually([](const auto& s) { return s.actors() >= 2; });
  auto batch = CollectAsync(0);
  // Each: the version (grant 0), then its half of the batch.
  for (Subscription* s : {a.get(), b.get()}) {
    proto::PolicyUpdate update;
    ASSERT_TRUE(s->reader->Read(&update));
    EXPECT_EQ(update.policy().version(), 0);
    EXPECT_EQ(update.grant_steps(), 0);
    ASSERT_TRUE(s->reader->Read(&update));
    EXPECT_EQ(update.grant_steps(), 500);
  }
  b->context.TryCancel();  // Actor 1 leaves owing 500 steps.
  proto::PolicyUpdate update;
  ASSERT_TRUE(a->reader->Read(&update));
  EXPECT_EQ(update.policy().version(), 0);
  EXPECT_EQ(update.grant_steps(), 500);
  ASSERT_TRUE(PushChunks(0, Chunks(0, 0, 1000)).ok());
  absl::StatusOr<CollectedBatch> got = batch.get();
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(Steps(got->chunks), 1000);
}

// Issue 10, defect 1: the only actor leaves 300 steps into a 1 000-step
// batch and comes back with the same id; it is granted the 700 steps the
// batch still lacks (before the fix the old grant outlived its stream, the
// new stream was granted nothing and the batch waited for good).
TEST_F(LearnerServiceTest, ActorThatReconnectsWithItsIdIsGrantedWhatIsMissing) {
  Start(1000, 0, 1);
  auto first = Subscribe(0);
  Eventually([](const auto& s) { return s.actors() >= 1; });
  auto batch = CollectAsync(0);
  proto::PolicyUpdate update;
  ASSERT_TRUE(first->reader->Read(&update));  // The version, grant 0.
  ASSERT_TRUE(first->reader->Read(&update));
  ASSERT_EQ(update.grant_steps(), 1000);
  ASSERT_TRUE(PushChunks(0, Chunks(0, 0, 300)).ok());
  first.reset();  // Cancels the stream.
  Eventually([](const auto& s) { return s.actors() == 0; });
  auto second = Subscribe(0);
  ASSERT_TRUE(second->reader->Read(&update));
  EXPECT_EQ(update.policy().version(), 0);
  EXPECT_EQ(update.grant_steps(), 0);
  ASSERT_TRUE(second->reader->Read(&update));  // Within its 30 s deadline.
  EXPECT_EQ(update.grant_steps(), 700);
  ASSERT_TRUE(PushChunks(0, Chunks(0, 0, 700)).ok());
  absl::StatusOr<CollectedBatch> got = batch.get();
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(Steps(got->chunks), 1000);
}

// Issue 36: a client that subscribes, receives its grant and never pushes
// held every batch for as long as it stayed connected. Its grant is now
// taken back after --grant-timeout (1 s here) and granted to the actor
// that pushes; the batch holds that actor's chunks, as they were sent.
TEST_F(LearnerServiceTest, ASubscriberThatNeverPushesDoesNotStallTheBatch) {
  Start(1000, 0, 2, "", 0, absl::Seconds(1));
  auto silent = Subscribe(0);
  auto worker = Subscribe(1);
  ASSERT_TRUE(Eventually([](const auto& s) { return s.actors() >= 2; }));
  const absl::Time start = absl::Now();
  auto batch = CollectAsync(0);
  proto::PolicyUpdate update;
  ASSERT_TRUE(worker->reader->Read(&update));  // The version, grant 0.
  ASSERT_TRUE(worker->reader->Read(&update));
  ASSERT_EQ(update.grant_steps(), 500);
  const std::vector<TrajectoryChunk> first = Chunks(1, 0, 500);
  ASSERT_TRUE(PushChunks(1, first).ok());
  ASSERT_TRUE(worker->reader->Read(&update));  // The silent one's share.
  EXPECT_EQ(update.policy().version(), 0);
  EXPECT_EQ(update.grant_steps(), 500);
  const std::vector<TrajectoryChunk> second = Chunks(1, 0, 500);
  ASSERT_TRUE(PushChunks(1, second).ok());
  absl::StatusOr<CollectedBatch> got = batch.get();
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_LT(absl::Now() - start, absl::Seconds(20)) << "1 s and a margin";
  std::vector<TrajectoryChunk> sent = first;
  sent.insert(sent.end(), second.begin(), second.end());
  ASSERT_EQ(got->chunks.size(), sent.size());
  for (size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(got->chunks[i].actor_id, 1);
    EXPECT_EQ(got->chunks[i].rewards, sent[i].rewards);
  }
  EXPECT_EQ(Status().revoked_grants(), 1);
  EXPECT_EQ(Status().actors(), 2) << "it keeps its subscription";
}

// The silent subscriber that pushes once its grant is gone has those
// chunks counted stale; it is granted its share of the next batch, and
// what it sends for it is admitted.
TEST_F(LearnerServiceTest, ChunksAfterARevokedGrantAreStaleAndLaterGrantsWork) {
  Start(200, 0, 2, "", 0, absl::Seconds(1));
  Join(0);  // Silent for the first batch.
  Join(1);
  auto first = CollectAsync(0);
  ASSERT_TRUE(PushChunks(1, Chunks(1, 0, 100)).ok());
  ASSERT_TRUE(Eventually([](const auto& s) { return s.revoked_grants() == 1; },
                         absl::Seconds(30)));
  ASSERT_TRUE(PushChunks(1, Chunks(1, 0, 100)).ok());
  ASSERT_TRUE(first.get().ok());
  auto second = CollectAsync(1);
  // Barred until it pushes: its chunk of version 1 is stale.
  const std::vector<TrajectoryChunk> late = Chunks(0, 1, 100);
  ASSERT_TRUE(PushChunks(0, {late[0]}).ok());
  EXPECT_EQ(last_summary_.stale_chunks(), 1);
  EXPECT_EQ(last_summary_.accepted_chunks(), 0);
  ASSERT_TRUE(PushChunks(1, Chunks(1, 1, 200)).ok());
  ASSERT_TRUE(second.get().ok());
  auto third = CollectAsync(2);
  ASSERT_TRUE(PushChunks(0, Chunks(0, 2, 100)).ok());
  EXPECT_EQ(last_summary_.stale_chunks(), 0);
  ASSERT_TRUE(PushChunks(1, Chunks(1, 2, 100)).ok());
  absl::StatusOr<CollectedBatch> batch = third.get();
  ASSERT_TRUE(batch.ok()) << batch.status();
  std::map<int, int64_t> by_actor;
  for (const TrajectoryChunk& c : batch->chunks)
    by_actor[c.actor_id] += c.length();
  EXPECT_EQ(by_actor[0], 100);
  EXPECT_EQ(by_actor[1], 100);
  EXPECT_EQ(service_->counters().stale_by_reason["grant_revoked"], 1);
}

// A subscriber that does not read its stream while the run goes on (a
// stuck actor, a proxy holding the stream) held one queued update per
// version on the learner, for as long as it stayed connected. Only the
// write in flight and one folded update wait now (update_queue.h): reading
// at last, it gets the updates gRPC had buffered, then the newest version,
// finished, and the stream ends OK. Its channel keeps HTTP/2's initial
// 64 KiB window (no BDP probing), so 60 updates of a Hopper policy cannot
// all be in gRPC's buffers.
TEST_F(LearnerServiceTest, ASubscriberThatDoesNotReadHoldsBackOneUpdate) {
  constexpr int kVersions = 60;
  Start(200, 1);  // Lag 1: the batch does not wait for the silent one.
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  auto slow_stub = proto::Learner::NewStub(
      grpc::CreateCustomChannel(absl::StrCat("127.0.0.1:", server_.port),
                                grpc::InsecureChannelCredentials(), args));
  auto slow = Subscribe(5, "hopper", slow_stub.get(), absl::Seconds(60));
  ASSERT_TRUE(Eventually([](const auto& s) { return s.actors() >= 1; }));
  for (int v = 0; v < kVersions; ++v) {
    auto batch = CollectAsync(v);
    ASSERT_TRUE(PushChunks(0, Chunks(0, v, 200)).ok()) << "version " << v;
    ASSERT_TRUE(batch.get().ok()) << "version " << v;
  }
  service_->Finish();
  proto::PolicyUpdate update, last;
  int read = 0;
  while (slow->reader->Read(&update)) {
    last = update;
    ++read;
  }
  EXPECT_TRUE(slow->Finish().ok());
  EXPECT_LT(read, kVersions / 2) << read << " updates read";
  EXPECT_EQ(last.policy().version(), kVersions - 1);
  EXPECT_TRUE(last.finished());
}

TEST_F(LearnerServiceTest, ManySubscribersAllReceiveTheVersion) {
  constexpr int kActors = 24;  // More long-lived streams than any pool.
  // Without quotas (lag 1), so the batch does not wait for all of them.
  Start(100, 1);
  std::vector<std::unique_ptr<Subscription>> subs;
  for (int i = 0; i < kActors; ++i) subs.push_back(Subscribe(i));
  Eventually([&](const auto& s) { return s.actors() >= kActors; });
  ASSERT_EQ(Status().actors(), kActors);
  auto batch = CollectAsync(0);
  for (auto& s : subs) {
    proto::PolicyUpdate update;
    ASSERT_TRUE(s->reader->Read(&update));
    EXPECT_EQ(update.policy().version(), 0);
  }
  ASSERT_TRUE(PushChunks(0, Chunks(0, 0, 100)).ok());
  EXPECT_TRUE(batch.get().ok());
}

// The key of a chunk's content, to find a chunk collected twice.
std::string ChunkKey(const TrajectoryChunk& c) {
  return absl::StrCat(c.actor_id, ":", c.policy_version, ":",
                      std::hash<std::string_view>()(std::string_view(
                          reinterpret_cast<const char*>(c.states.data()),
                          c.states.size() * sizeof(double))));
}

// The resident set size of this process, in MiB (from /proc/self/status).
double RssMiB() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024;
  }
  return 0.0;
}

// Issue 10, "load held": 32 actors' Subscribe and PushTrajectories streams
// at once (threads of this process, each with its own channel and real
// Hopper chunks of the actor's default length), 6 batches of 32 x 512
// steps: every chunk sent is in exactly one batch, none is rejected or
// stale, nothing deadlocks (each wait bounded, the whole within 60 s), and
// the process's memory stays bounded.
TEST_F(LearnerServiceTest, ThirtyTwoActorsUnderLoadLoseAndRepeatNothing) {
  constexpr int kActors = 32;
  constexpr int kGrant = 512;
  constexpr int kBatches = 6;
  Start(kActors * kGrant, 0, kActors);
  const double rss_start = RssMiB();
  const auto give_up = absl::Now() + absl::Seconds(60);
  std::vector<std::vector<std::string>> sent(kActors);
  std::vector<std::thread> actors;
  for (int id = 0; id < kActors; ++id) {
    actors.emplace_back([this, id, give_up, &sent] {
      auto stub = StubWithToken("");
      auto subscription =
          Subscribe(id, "hopper", stub.get(), absl::Seconds(70));
      grpc::ClientContext push_context;
      push_context.set_deadline(absl::ToChronoTime(give_up + absl::Seconds(5)));
      proto::PushSummary summary;
      ActorCore core(task_, ActorOptions{.actor_id = id, .seed = 100u + id});
      proto::PolicyUpdate update;
      // As the actor does: the push stream opens once the subscription's
      // first update has come (its header must name a subscribed id).
      ASSERT_TRUE(subscription->reader->Read(&update)) << "actor " << id;
      auto writer = stub->PushTrajectories(&push_context, &summary);
      ASSERT_TRUE(writer->Write(Header(id)));
      do {
        if (update.grant_steps() == 0) continue;
        EXPECT_TRUE(core.SetPolicy(Snapshot(update.policy().version())).ok());
        for (const TrajectoryChunk& c : core.Collect(update.grant_steps())) {
          sent[id].push_back(ChunkKey(c));
          ASSERT_TRUE(writer->Write(ChunkMessage(c))) << "actor " << id;
        }
      } while (subscription->reader->Read(&update));
      writer->WritesDone();
      EXPECT_TRUE(writer->Finish().ok()) << "actor " << id;
    });
  }
  std::vector<std::string> collected;
  for (int64_t version = 0; version < kBatches; ++version) {
    auto batch = std::async(std::launch::async, [this, version] {
      return service_->Collect(Snapshot(version));
    });
    if (batch.wait_until(absl::ToChronoTime(give_up)) !=
        std::future_status::ready) {
      ADD_FAILURE() << "batch " << version << " not complete within 60 s";
      service_->Stop();
      break;
    }
    absl::StatusOr<CollectedBatch> got = batch.get();
    ASSERT_TRUE(got.ok()) << got.status();
    EXPECT_EQ(Steps(got->chunks), kActors * kGrant) << "batch " << version;
    for (const TrajectoryChunk& c : got->chunks) {
      EXPECT_EQ(c.policy_version, version);
      collected.push_back(ChunkKey(c));
    }
  }
  service_->Finish();
  for (std::thread& t : actors) t.join();
  std::vector<std::string> all_sent;
  for (const auto& keys : sent) {
    all_sent.insert(all_sent.end(), keys.begin(), keys.end());
  }
  std::sort(all_sent.begin(), all_sent.end());
  std::sort(collected.begin(), collected.end());
  EXPECT_EQ(std::adjacent_find(collected.begin(), collected.end()),
            collected.end())
      << "a chunk is in two batches";
  EXPECT_EQ(collected, all_sent);
  const proto::LearnerStatus status = Status();
  EXPECT_EQ(status.accepted_chunks(), static_cast<int64_t>(all_sent.size()));
  EXPECT_EQ(status.rejected_chunks(), 0);
  EXPECT_EQ(status.stale_chunks(), 0);
  const double rss_end = RssMiB();
  std::printf(
      "load: %zu chunks from %d actors in %d batches; RSS %.0f MiB at "
      "start, %.0f MiB at end\n",
      all_sent.size(), kActors, kBatches, rss_start, rss_end);
  EXPECT_LT(rss_end, rss_start + 1024) << "memory grew by more than 1 GiB";
}

// Issue 13 (--metrics-listen): counters() tells the stale chunks apart by
// why they were dropped.
TEST_F(LearnerServiceTest, StaleChunksAreCountedByReason) {
  Start(200);
  auto first = CollectAsync(0);
  const std::vector<TrajectoryChunk> old = Chunks(0, 0, 200);
  ASSERT_TRUE(PushChunks(0, old).ok());
  ASSERT_TRUE(first.get().ok());
  ASSERT_TRUE(PushChunks(0, {old[0]}).ok());  // Its batch has closed.
  ASSERT_TRUE(Push({Header(0, "an-earlier-run"), ChunkMessage(old[0])}).ok());
  auto second = CollectAsync(1);
  ASSERT_TRUE(PushChunks(0, {old[0]}).ok());  // Version 0 under 1.
  ASSERT_TRUE(PushChunks(0, Chunks(0, 1, 200)).ok());
  ASSERT_TRUE(second.get().ok());
  using Counts = std::map<std::string, int64_t>;
  EXPECT_EQ(service_->counters().stale_by_reason,
            (Counts{{"batch_closed", 1}, {"restarted", 1}, {"too_old", 1}}));
  EXPECT_EQ(service_->counters().status.stale_chunks(), 3);
}

// Issue 13: and the refused ones.
TEST_F(LearnerServiceTest, RejectedChunksAreCountedByReason) {
  Start(100, 1, 0, "", 250);
  // Before any version is published, every chunk's version is unknown.
  EXPECT_EQ(PushChunks(0, Chunks(0, 0, 50)).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  auto first = CollectAsync(0);
  ASSERT_TRUE(PushChunks(0, Chunks(0, 0, 100)).ok());
  ASSERT_TRUE(first.get().ok());
  ASSERT_TRUE(PushChunks(0, Chunks(0, 0, 200)).ok());
  EXPECT_EQ(PushChunks(0, Chunks(0, 0, 100)).error_code(),
            grpc::StatusCode::RESOURCE_EXHAUSTED);
  using Counts = std::map<std::string, int64_t>;
  EXPECT_EQ(service_->counters().rejected_by_reason,
            (Counts{{"batch_full", 1}, {"invalid", 1}}));
}

}  // namespace
}  // namespace shrinkrl
