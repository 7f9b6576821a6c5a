// Benchmarks of the model server (issue: model-server core): one Adam step
// of the Hopper dynamics model ((17 + 3) -> 512 -> 512 -> 18, ReLU, batch
// 512), and Imagine with the paper's defaults (25 000 steps, horizon 30) on
// Hopper, with a model trained on random-action data. Imagine's samples/s
// counts the steps it returned: rollouts that the model ends early
// (predicted falls) return fewer than 25 000. And the checksum and the
// write of a snapshot of that size.
#include <benchmark/benchmark.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/checkpoint.h"
#include "common/crc32c.h"
#include "common/envs/env.h"
#include "common/file_util.h"
#include "common/gaussian_policy.h"
#include "common/gemm.h"
#include "common/normalizer.h"
#include "common/rpc/rpc.h"
#include "common/wire.h"
#include "learner/rpc/remote_model.h"
#include "model_server/dynamics_model.h"
#include "model_server/model_server.h"
#include "model_server/model_state_files.h"
#include "model_server/rpc/model_service.h"
#include "tests/bench/bench_hopper.h"

namespace shrinkrl {
namespace {

// Real random-action chunks of Hopper, cut at episode ends.
std::vector<TrajectoryChunk> RandomChunks(int num_steps, uint64_t seed) {
  const auto task = Hopper();
  const TaskSpec& spec = task->spec();
  const int sd = spec.model_state_dim(), ad = spec.act_dim;
  Env env(task, seed, 1.0);
  Rng rng(seed + 1);
  std::vector<double> state(sd), next(sd), action(ad);
  std::vector<TrajectoryChunk> chunks;
  int steps = 0;
  while (steps < num_steps) {
    env.Reset(state);
    TrajectoryChunk c;
    c.env_id = spec.id;
    c.state_dim = sd;
    c.act_dim = ad;
    c.states = state;
    for (;;) {
      for (double& a : action) a = rng.Uniform(-1.0, 1.0);
      const int t = env.elapsed_steps();
      const StepResult r = env.Step(action, next);
      if (!r.status.ok()) break;
      c.actions.insert(c.actions.end(), action.begin(), action.end());
      c.log_probs.push_back(0.0);
      c.rewards.push_back(r.reward);
      c.episode_steps.push_back(t);
      c.states.insert(c.states.end(), next.begin(), next.end());
      if (r.terminated || r.truncated) {
        c.terminated = r.terminated;
        c.truncated = r.truncated;
        break;
      }
    }
    if (c.length() == 0) continue;
    steps += c.length();
    chunks.push_back(std::move(c));
  }
  return chunks;
}

// The fastest of three runs of `f`, in seconds.
template <typename F>
double BestOf3(F f) {
  double best = 1e30;
  for (int i = 0; i < 3; ++i) {
    const auto start = std::chrono::steady_clock::now();
    f();
    best = std::min(best, std::chrono::duration<double>(
                              std::chrono::steady_clock::now() - start)
                              .count());
  }
  return best;
}

// The size of `c` as a TrajectoryChunk message on the wire.
int64_t WireBytes(const TrajectoryChunk& c) {
  proto::TrajectoryChunk wire;
  ToProto(c, &wire);
  return static_cast<int64_t>(wire.ByteSizeLong());
}

// A model service on 127.0.0.1:<free port> around `core`, with a
// RemoteModel connected to it; its state directory is removed at the end.
class LoopbackModel {
 public:
  LoopbackModel(std::shared_ptr<const LoadedTask> task,
                std::unique_ptr<ModelServer> core)
      : state_dir_((std::filesystem::temp_directory_path() /
                    absl::StrCat("shrinkrl-bench-", getpid()))
                       .string()) {
    std::filesystem::create_directories(state_dir_);
    const std::string env_id = task->spec().id;
    service_ = std::make_unique<ModelService>(std::move(task), std::move(core),
                                              state_dir_);
    auto started = rpc::StartServer("127.0.0.1:0", {service_.get()});
    SHRINKRL_CHECK(started.ok(), "cannot start the model service");
    server_ = std::move(started->server);
    auto client = RemoteModel::Create(absl::StrCat("127.0.0.1:", started->port),
                                      env_id, absl::Seconds(10));
    SHRINKRL_CHECK(client.ok(), "cannot connect to the model service");
    client_ = *std::move(client);
  }
  ~LoopbackModel() {
    client_.reset();
    server_->Shutdown(rpc::Deadline(absl::Seconds(5)));
    server_.reset();
    service_.reset();
    std::filesystem::remove_all(state_dir_);
  }
  RemoteModel& client() { return *client_; }

 private:
  std::string state_dir_;
  std::unique_ptr<ModelService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<RemoteModel> client_;
};

// Arg blas: 1 = the large products through OpenBLAS (the default), 0 = all
// through Eigen, in the same run.
void BM_DynamicsTrainStep(benchmark::State& state) {
  SetBlasEnabled(state.range(0) != 0);
  const TaskSpec& spec = Hopper()->spec();
  const int sd = spec.model_state_dim(), ad = spec.act_dim, batch = 512;
  Rng rng(1);
  DynamicsModel<float> model(sd, ad, spec.translation_indices);
  RowMatrix<double> s(batch, sd), a(batch, ad), s_next(batch, sd);
  for (int i = 0; i < batch; ++i) {
    for (int j = 0; j < sd; ++j) {
      s(i, j) = rng.Normal();
      s_next(i, j) = s(i, j) + 0.1 * rng.Normal();
    }
    for (int j = 0; j < ad; ++j) a(i, j) = rng.Uniform(-1.0, 1.0);
  }
  model.Reset(s, a, s_next, rng);
  RowMatrix<float> x, y;
  model.MakeInputs(s, a, &x);
  model.MakeTargets(s, s_next, &y);
  DynamicsModel<float>::Workspace ws;
  for (auto _ : state) {
    benchmark::DoNotOptimize(model.TrainStep(x, y, &ws));
  }
  state.SetItemsProcessed(state.iterations() * batch);
  // Multiply-adds of one step: forward, then both backward products of
  // every layer but the first (which has no input gradient).
  const std::vector<int> sizes = model.net().sizes();
  double flops = 0.0;
  for (size_t l = 0; l + 1 < sizes.size(); ++l) {
    flops += 2.0 * batch * sizes[l] * sizes[l + 1] * (l == 0 ? 2 : 3);
  }
  state.counters["GFLOPs"] = benchmark::Counter(
      flops * 1e-9 * state.iterations(), benchmark::Counter::kIsRate);
  SetBlasEnabled(true);
}
BENCHMARK(BM_DynamicsTrainStep)
    ->ArgName("blas")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond);

// The machine's single-precision product rate: C = A B, 512 x 512 x 512,
// through Gemm (blas:1, OpenBLAS) or Eigen (blas:0), checked once against
// a double-precision product.
void BM_Sgemm512(benchmark::State& state) {
  SetBlasEnabled(state.range(0) != 0);
  constexpr int kN = 512;
  Rng rng(7);
  RowMatrix<float> a(kN, kN), b(kN, kN), c(kN, kN);
  for (float* m : {a.data(), b.data()}) {
    for (int i = 0; i < kN * kN; ++i) m[i] = static_cast<float>(rng.Normal());
  }
  Gemm(false, false, kN, kN, kN, a.data(), kN, b.data(), kN, 0.0f, c.data(),
       kN);
  const RowMatrix<double> want = a.cast<double>() * b.cast<double>();
  const double error = (c.cast<double>() - want).cwiseAbs().maxCoeff();
  SHRINKRL_CHECK(error < 1e-3 * want.cwiseAbs().maxCoeff(),
                 "sgemm disagrees with the double-precision product");
  for (auto _ : state) {
    Gemm(false, false, kN, kN, kN, a.data(), kN, b.data(), kN, 0.0f, c.data(),
         kN);
    benchmark::DoNotOptimize(c.data());
  }
  state.counters["GFLOPs"] =
      benchmark::Counter(2.0 * kN * kN * kN * 1e-9 * state.iterations(),
                         benchmark::Counter::kIsRate);
  SetBlasEnabled(true);
}
BENCHMARK(BM_Sgemm512)
    ->ArgName("blas")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond);

// Arg remote: 0 = the core's Imagine in process; 1 = the same request
// through RemoteModel and the model service on loopback (issue 11,
// "Transport"), with the in-process time of the same call measured first
// (best of 3) for x_in_process = in-process time / remote time.
void BM_Imagine(benchmark::State& state) {
  const bool remote = state.range(1) != 0;
  const auto task = Hopper();
  const TaskSpec& spec = task->spec();
  ModelServerOptions options;
  options.sync_model = true;
  auto server = ModelServer::Create(task, options);
  SHRINKRL_CHECK(server.ok(), "cannot create the model server");
  const std::vector<TrajectoryChunk> chunks = RandomChunks(5000, 3);
  RunningNormalizer normalizer(spec.obs_dim);
  for (const TrajectoryChunk& c : chunks) {
    SHRINKRL_CHECK((*server)->AddTransitions(c).ok(), "bad chunk");
    for (int t = 0; t <= c.length(); ++t) {
      normalizer.Update(std::span<const double>(c.state(t), spec.obs_dim));
    }
  }
  SHRINKRL_CHECK((*server)->OnPolicyIteration(0).ok(), "training failed");

  GaussianPolicy<float> policy(spec.obs_dim, spec.act_dim);
  Rng rng(4);
  policy.Init(rng);
  ImagineRequest request;
  request.policy = MakeSnapshot(0, policy, normalizer);
  request.num_steps = static_cast<int>(state.range(0));
  request.horizon = 30;
  double in_process = 0.0;
  std::unique_ptr<LoopbackModel> loopback;
  if (remote) {
    in_process = BestOf3([&] {
      SHRINKRL_CHECK((*server)->Imagine(request).ok(), "Imagine failed");
    });
    loopback = std::make_unique<LoopbackModel>(task, *std::move(server));
  }
  int64_t steps = 0, bytes = 0;
  double seconds = 0.0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    auto out = remote ? loopback->client().Imagine(request)
                      : (*server)->Imagine(request);
    seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count();
    SHRINKRL_CHECK(out.ok(), "Imagine failed");
    for (const TrajectoryChunk& c : *out) {
      steps += c.length();
      if (remote) bytes += WireBytes(c);
    }
    ++request.seed;
  }
  state.SetItemsProcessed(steps);
  state.counters["steps_per_call"] =
      static_cast<double>(steps) / state.iterations();
  if (remote) {
    state.counters["MB_per_s"] = bytes / seconds / 1e6;
    state.counters["us_per_step"] = 1e6 * seconds / steps;
    state.counters["x_in_process"] =
        in_process / (seconds / state.iterations());
  }
}
BENCHMARK(BM_Imagine)
    ->ArgNames({"steps", "remote"})
    ->Args({25'000, 0})
    ->Args({25'000, 1})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// The checksum of a PPO-MBS model snapshot's size (30 MB on Hopper: the
// 50 000-transition replay buffer and the model with its Adam moments),
// taken once when the snapshot is written and once when it is read:
// instruction:1 is Crc32c (the crc32 instruction where the CPU has it),
// instruction:0 the byte-wise table it replaced, in the same run.
void BM_SnapshotChecksum(benchmark::State& state) {
  const bool instruction = state.range(0) != 0;
  std::string bytes(30'000'000, '\0');
  Rng rng(5);
  for (char& c : bytes) c = static_cast<char>(rng.Next() & 0xFF);
  uint32_t crc = 0;
  for (auto _ : state) {
    crc ^= instruction ? Crc32c(bytes) : Crc32cPortable(bytes);
    benchmark::DoNotOptimize(crc);
  }
  state.SetBytesProcessed(state.iterations() * bytes.size());
}
BENCHMARK(BM_SnapshotChecksum)
    ->ArgName("instruction")
    ->Arg(1)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond);

// Writing a PPO-MBS model snapshot of Hopper (a model server holding
// 50 000 random-action transitions) the way every iteration does, with
// fsync, to a temporary folder: streamed:1 is WriteCheckpoint (the payload
// serialized in pieces), streamed:0 the code it replaced (the file's bytes
// assembled in memory by EncodeCheckpoint, then written), in the same run.
void BM_WriteSnapshot(benchmark::State& state) {
  const bool streamed = state.range(0) != 0;
  auto server = ModelServer::Create(Hopper(), ModelServerOptions());
  SHRINKRL_CHECK(server.ok(), "cannot create the model server");
  for (const TrajectoryChunk& c : RandomChunks(50'000, 6)) {
    SHRINKRL_CHECK((*server)->AddTransitions(c).ok(), "bad chunk");
  }
  proto::Checkpoint snapshot;
  (*server)->ToCheckpoint(&snapshot);
  std::string dir = (std::filesystem::temp_directory_path() /
                     "shrinkrl-bench-snapshot.XXXXXX")
                        .string();
  SHRINKRL_CHECK(mkdtemp(dir.data()) != nullptr, "cannot make a folder");
  const std::string path = dir + "/model-000001.ckpt";
  for (auto _ : state) {
    const absl::Status written =
        streamed ? WriteCheckpoint(path, snapshot)
                 : WriteFileAtomically(path, EncodeCheckpoint(snapshot));
    SHRINKRL_CHECK(written.ok(), "cannot write the snapshot");
  }
  const int64_t bytes = std::filesystem::file_size(path);
  state.SetBytesProcessed(state.iterations() * bytes);
  state.counters["MB"] = bytes / 1e6;
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_WriteSnapshot)
    ->ArgName("streamed")
    ->Arg(1)
    ->Arg(0)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// One iteration's snapshot of the replay buffer once it is full (50 000
// Hopper transitions, 5 000 new each iteration, no model yet): segmented:1
// writes the new transitions as a segment and a checkpoint naming the
// others (ModelStateFiles), segmented:0 the whole buffer into the
// checkpoint, as before segments; both with fsync, in the same run.
void BM_SnapshotIteration(benchmark::State& state) {
  const bool segmented = state.range(0) != 0;
  auto server = ModelServer::Create(Hopper(), ModelServerOptions());
  SHRINKRL_CHECK(server.ok(), "cannot create the model server");
  const std::vector<TrajectoryChunk> iteration = RandomChunks(5000, 7);
  for (const TrajectoryChunk& c : RandomChunks(50'000, 6)) {
    SHRINKRL_CHECK((*server)->AddTransitions(c).ok(), "bad chunk");
  }
  std::string dir = (std::filesystem::temp_directory_path() /
                     "shrinkrl-bench-segments.XXXXXX")
                        .string();
  SHRINKRL_CHECK(mkdtemp(dir.data()) != nullptr, "cannot make a folder");
  ModelStateFiles files(dir, 0);
  // Iteration 0 writes the whole buffer either way.
  proto::Checkpoint first;
  (*server)->ToCheckpoint(&first);
  SHRINKRL_CHECK(files.Write(0, std::move(first)).ok(), "cannot write");
  int64_t i = 1, bytes = 0;
  for (auto _ : state) {
    state.PauseTiming();
    for (const TrajectoryChunk& c : iteration) {
      SHRINKRL_CHECK((*server)->AddTransitions(c).ok(), "bad chunk");
    }
    std::set<std::string> before;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      before.insert(e.path().filename().string());
    }
    state.ResumeTiming();
    proto::Checkpoint snapshot;
    absl::Status written;
    if (segmented) {
      (*server)->ToCheckpoint(&snapshot, files.BufferFrom());
      written = files.Write(i, std::move(snapshot));
    } else {
      (*server)->ToCheckpoint(&snapshot);
      written = WriteCheckpoint(files.PathOf(i), snapshot);
      PruneCheckpoints(dir, "model", 3);
    }
    SHRINKRL_CHECK(written.ok(), "cannot write the snapshot");
    state.PauseTiming();
    bytes = 0;  // The files this iteration wrote.
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      if (!before.contains(e.path().filename().string())) {
        bytes += e.file_size();
      }
    }
    ++i;
    state.ResumeTiming();
  }
  state.counters["MB_written"] = bytes / 1e6;
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_SnapshotIteration)
    ->ArgName("segmented")
    ->Arg(1)
    ->Arg(0)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// One scheduled training of the model server with the paper's schedule and
// sizes (25 000 of 37 500 training transitions of Hopper, 10 passes of 512,
// 512x512 members): the single model (members:1 gaussian:0) against an
// ensemble of 7 Gaussian members with 5 elites (MBPO's sizes), in the same
// run. Counters: the process's CPU seconds per training (all threads; the
// members train on as many threads as there are cores, at most one each)
// and the trained models' parameters and Adam moments in MB (the served
// copy doubles it until the next training starts).
void BM_ModelTraining(benchmark::State& state) {
  ModelServerOptions options;
  options.sync_model = true;
  options.ensemble = {.members = static_cast<int>(state.range(0)),
                      .elites = static_cast<int>(state.range(1))};
  options.model.gaussian = state.range(2) != 0;
  auto server = ModelServer::Create(Hopper(), options);
  SHRINKRL_CHECK(server.ok(), "cannot create the model server");
  for (const TrajectoryChunk& c : RandomChunks(50'000, 6)) {
    SHRINKRL_CHECK((*server)->AddTransitions(c).ok(), "bad chunk");
  }
  const auto cpu_seconds = [] {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) +
           1e-9 * static_cast<double>(t.tv_nsec);
  };
  int64_t iteration = 0;
  double cpu = 0.0;
  for (auto _ : state) {
    const double before = cpu_seconds();
    SHRINKRL_CHECK((*server)->OnPolicyIteration(iteration).ok(),
                   "training failed");
    cpu += cpu_seconds() - before;
    iteration += options.train_every;
  }
  proto::Checkpoint c;
  (*server)->ToCheckpoint(&c);
  int64_t bytes = 0;
  for (const proto::Tensor& t : c.tensors()) {
    if (t.name().starts_with("model_server/train_model/")) {
      bytes += static_cast<int64_t>(t.values_size()) * 4;
    }
  }
  for (const proto::AdamState& a : c.adam()) {
    bytes +=
        static_cast<int64_t>(a.m().values_size() + a.v().values_size()) * 4;
  }
  state.counters["cpu_s"] = cpu / static_cast<double>(state.iterations());
  state.counters["model_MB"] = static_cast<double>(bytes) / 1e6;
}
BENCHMARK(BM_ModelTraining)
    ->ArgNames({"members", "elites", "gaussian"})
    ->Args({1, 1, 0})
    ->Args({7, 5, 1})
    ->Iterations(2)
    ->UseRealTime()
    ->Unit(benchmark::kSecond);

}  // namespace
}  // namespace shrinkrl

int main(int argc, char** argv) {
  // Which OpenBLAS kernel ran (0.3.21 may misdetect recent CPUs; only a
  // benchmark run, never the library, may set OPENBLAS_CORETYPE).
  benchmark::AddCustomContext(
      "blas", shrinkrl::HaveBlas() ? "OpenBLAS " + shrinkrl::BlasCoreName()
                                   : std::string("none (Eigen only)"));
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
