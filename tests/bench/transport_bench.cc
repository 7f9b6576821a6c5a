// Transport benchmarks (issue 11, "Transport"): what the gRPC paths carry on
// loopback, beside the rate they must keep up with, in the same run.
//
// - BM_ActorProduction: one actor's stand-alone production rate (ActorCore,
//   Hopper, one environment, the learner's initial policy), the reference.
// - BM_LearnerIngest/actors:N: the learner service collecting batches of
//   20 000 Hopper steps from N loopback actors (threads of this process,
//   each with its own channel, Subscribe and PushTrajectories streams). The
//   actors push chunks made once beforehand (128 steps, the actor's default
//   --chunk-length), so the figure is the transport's and the service's
//   alone. Counters: transitions/s, bytes/s (serialized chunks), µs per
//   transition, and x_one_actor = ingest rate / BM_ActorProduction's rate.
// Imagine's streaming is measured beside the in-process call in
// model_server_bench (BM_Imagine/remote:1).
//
// Two cores run the actors' threads and the service together, as on one
// machine; on separate hosts the service's share is what counts.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "actor/actor_core.h"
#include "common/check.h"
#include "common/envs/env.h"
#include "common/rpc/rpc.h"
#include "common/wire.h"
#include "learner/learner.h"
#include "learner/rpc/learner_service.h"
#include "proto/learner.grpc.pb.h"
#include "tests/bench/bench_hopper.h"

namespace shrinkrl {
namespace {

constexpr int kBatchSteps = 20'000;

PolicySnapshot InitialPolicy() {
  auto learner = Learner::Create(TrainConfig{}, Hopper());
  SHRINKRL_CHECK(learner.ok(), "cannot create the learner");
  return (*learner)->Snapshot();
}

double Seconds(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

// Steps per second of one stand-alone actor, measured once per process
// (over 20 000 steps) so that every benchmark's ratio uses the same figure.
double OneActorRate() {
  static const double rate = [] {
    ActorCore core(Hopper(), ActorOptions{.seed = 1});
    SHRINKRL_CHECK(core.SetPolicy(InitialPolicy()).ok(), "bad policy");
    core.Collect(1000);  // Warm-up.
    const auto start = std::chrono::steady_clock::now();
    core.Collect(kBatchSteps);
    return kBatchSteps / Seconds(std::chrono::steady_clock::now() - start);
  }();
  return rate;
}

void BM_ActorProduction(benchmark::State& state) {
  ActorCore core(Hopper(), ActorOptions{.seed = 1});
  SHRINKRL_CHECK(core.SetPolicy(InitialPolicy()).ok(), "bad policy");
  int64_t steps = 0;
  for (auto _ : state) {
    for (const TrajectoryChunk& c : core.Collect(5000)) steps += c.length();
  }
  state.SetItemsProcessed(steps);
  state.counters["one_actor_steps_per_s"] = OneActorRate();
}
BENCHMARK(BM_ActorProduction)->Unit(benchmark::kMillisecond);

// One loopback actor of BM_LearnerIngest: subscribes, then answers every
// grant with its pre-made chunks (cycled, restamped with the version).
class LoopbackActor {
 public:
  LoopbackActor(const std::string& address, int id,
                std::vector<proto::PushRequest> chunks)
      : id_(id), chunks_(std::move(chunks)) {
    thread_ = std::thread([this, address] { Run(address); });
  }
  ~LoopbackActor() { thread_.join(); }
  int64_t bytes_sent() const { return bytes_sent_.load(); }

 private:
  void Run(const std::string& address) {
    auto stub = proto::Learner::NewStub(rpc::MakeChannel(address));
    grpc::ClientContext subscribe_context;
    subscribe_context.set_deadline(rpc::Deadline(absl::Minutes(30)));
    proto::SubscribeRequest request;
    request.set_actor_id(id_);
    request.set_env_id(Hopper()->spec().id);
    request.set_spec_hash(Hopper()->spec_hash());
    auto reader = stub->Subscribe(&subscribe_context, request);
    grpc::ClientContext push_context;
    push_context.set_deadline(rpc::Deadline(absl::Minutes(30)));
    proto::PushSummary summary;
    std::unique_ptr<grpc::ClientWriter<proto::PushRequest>> writer;
    size_t next = 0;
    proto::PolicyUpdate update;
    while (reader->Read(&update) && !update.finished()) {
      if (writer == nullptr) {
        writer = stub->PushTrajectories(&push_context, &summary);
        proto::PushRequest header;
        header.mutable_header()->set_actor_id(id_);
        header.mutable_header()->set_env_id(Hopper()->spec().id);
        header.mutable_header()->set_spec_hash(Hopper()->spec_hash());
        header.mutable_header()->set_run_id(update.run_id());
        SHRINKRL_CHECK(writer->Write(header), "the push stream closed");
      }
      for (int64_t owed = update.grant_steps(); owed > 0;) {
        proto::PushRequest& m = chunks_[next++ % chunks_.size()];
        m.mutable_chunk()->set_policy_version(update.policy().version());
        SHRINKRL_CHECK(writer->Write(m), "the push stream closed");
        bytes_sent_ += static_cast<int64_t>(m.ByteSizeLong());
        owed -= m.chunk().rewards_size();
      }
    }
    if (writer != nullptr) {
      writer->WritesDone();
      writer->Finish().IgnoreError();
    }
    subscribe_context.TryCancel();
    while (reader->Read(&update)) {
    }
    reader->Finish().IgnoreError();
  }

  const int id_;
  std::vector<proto::PushRequest> chunks_;
  std::atomic<int64_t> bytes_sent_{0};
  std::thread thread_;
};

void BM_LearnerIngest(benchmark::State& state) {
  const int actors = static_cast<int>(state.range(0));
  const PolicySnapshot policy = InitialPolicy();
  LearnerService service(
      Hopper(),
      LearnerServiceOptions{
          .run_id = "bench", .batch_steps = kBatchSteps, .min_actors = actors});
  auto started = rpc::StartServer("127.0.0.1:0", {&service});
  SHRINKRL_CHECK(started.ok(), "cannot start the learner service");
  const std::string address = absl::StrCat("127.0.0.1:", started->port);
  std::vector<std::unique_ptr<LoopbackActor>> loopback;
  for (int id = 0; id < actors; ++id) {
    ActorCore core(Hopper(), ActorOptions{.actor_id = id, .seed = 10u + id});
    SHRINKRL_CHECK(core.SetPolicy(policy).ok(), "bad policy");
    std::vector<proto::PushRequest> chunks;
    for (const TrajectoryChunk& c : core.Collect(kBatchSteps / actors + 128)) {
      ToProto(c, chunks.emplace_back().mutable_chunk());
    }
    loopback.push_back(
        std::make_unique<LoopbackActor>(address, id, std::move(chunks)));
  }
  int64_t steps = 0, version = 0;
  double seconds = 0.0;
  for (auto _ : state) {
    PolicySnapshot s = policy;
    s.version = version++;
    const auto start = std::chrono::steady_clock::now();
    absl::StatusOr<CollectedBatch> batch = service.Collect(s);
    seconds += Seconds(std::chrono::steady_clock::now() - start);
    SHRINKRL_CHECK(batch.ok(), "Collect failed");
    for (const TrajectoryChunk& c : batch->chunks) steps += c.length();
  }
  service.Finish();
  int64_t bytes = 0;
  for (const auto& a : loopback) bytes += a->bytes_sent();
  loopback.clear();  // Joins the actors' threads.
  started->server->Shutdown(rpc::Deadline(absl::Seconds(5)));
  const double rate = steps / seconds;
  state.SetItemsProcessed(steps);
  state.counters["transitions_per_s"] = rate;
  state.counters["MB_per_s"] = bytes / seconds / 1e6;
  state.counters["us_per_transition"] = 1e6 / rate;
  state.counters["x_one_actor"] = rate / OneActorRate();
}
BENCHMARK(BM_LearnerIngest)
    ->ArgName("actors")
    ->Arg(1)
    ->Arg(2)
    ->Arg(4)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace shrinkrl

BENCHMARK_MAIN();
