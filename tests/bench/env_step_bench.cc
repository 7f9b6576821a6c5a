// Environment stepping rate on one core, per registered task, in three
// modes over identical physics:
//   raw    mj_step x frame_skip per env step (+ the same resets): the
//          physical limit;
//   env    Env::Step (clip, step, encode, r(s,a,s'), done(s'));
//   actor  env plus a 64x64 tanh Mlp<float> forward and Gaussian sampling
//          per step, as an actor does.
// All three replay one precomputed action sequence with the episode ends of
// an Env dry run, so they simulate the same states (the actor's sampled
// action is computed and kept, not applied). The modes run in alternating
// chunks of kChunk steps inside one benchmark, each chunk timed by thread
// CPU time, so load from other processes hits all three alike. Prints a
// table of the medians over repetitions at the end:
//   build-NAME/tests/bench_env_step_bench [--benchmark_filter=hopper]
#include <mujoco/mujoco.h>
#include <time.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "benchmark/benchmark.h"
#include "common/envs/env.h"
#include "common/envs/tasks.h"
#include "common/mlp.h"
#include "common/random.h"

namespace shrinkrl {
namespace {

constexpr int kScheduleSteps = 2000;
constexpr int kChunk = 50;
constexpr uint64_t kSeed = 1;

// One task's replayable schedule: actions and where episodes end.
struct Schedule {
  std::shared_ptr<const LoadedTask> task;
  std::vector<std::vector<double>> actions;
  std::vector<bool> reset_after;
};

Schedule MakeSchedule(const std::string& id) {
  Schedule schedule;
  schedule.task = *LoadedTask::Load(id);
  const TaskSpec& spec = schedule.task->spec();
  Env env(schedule.task, kSeed, 1.0);
  std::vector<double> s(spec.model_state_dim());
  env.Reset(s);
  for (int t = 0; t < kScheduleSteps; ++t) {
    std::vector<double> a(spec.act_dim);
    for (int j = 0; j < spec.act_dim; ++j) {
      const double mid = 0.5 * (spec.act_low[j] + spec.act_high[j]);
      const double half = 0.5 * (spec.act_high[j] - spec.act_low[j]);
      a[j] = mid + 0.8 * half * std::sin(0.3 * t * (j + 1) + j);
    }
    const StepResult r = env.Step(a, s);
    const bool end = r.terminated || r.truncated || !r.status.ok() ||
                     t + 1 == kScheduleSteps;
    if (end) env.Reset(s);
    schedule.actions.push_back(std::move(a));
    schedule.reset_after.push_back(end);
  }
  return schedule;
}

double ThreadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// Bare MuJoCo: ctrl, frame_skip x mj_step, the task's reset.
class RawRunner {
 public:
  explicit RawRunner(const Schedule& schedule)
      : schedule_(schedule),
        model_(schedule.task->model()),
        data_(mj_makeData(model_)),
        rng_(kSeed) {
    Reset();
  }
  ~RawRunner() { mj_deleteData(data_); }

  void Run(int steps) {
    const int frame_skip = schedule_.task->spec().frame_skip;
    for (int i = 0; i < steps; ++i) {
      const std::vector<double>& a = schedule_.actions[t_];
      for (size_t j = 0; j < a.size(); ++j) data_->ctrl[j] = a[j];
      for (int k = 0; k < frame_skip; ++k) mj_step(model_, data_);
      if (schedule_.reset_after[t_]) Reset();
      t_ = (t_ + 1) % kScheduleSteps;
    }
    benchmark::DoNotOptimize(data_->qpos[0]);
  }

 private:
  void Reset() {
    mj_resetData(model_, data_);
    schedule_.task->task().Reset(model_, data_, 1.0, rng_);
  }
  const Schedule& schedule_;
  const mjModel* model_;
  mjData* data_;
  Rng rng_;
  int t_ = 0;
};

// Env::Step, optionally with the policy an actor evaluates per step.
class EnvRunner {
 public:
  EnvRunner(const Schedule& schedule, bool with_policy)
      : schedule_(schedule),
        with_policy_(with_policy),
        env_(schedule.task, kSeed, 1.0),
        state_(schedule.task->spec().model_state_dim()),
        policy_({schedule.task->spec().obs_dim, 64, 64,
                 schedule.task->spec().act_dim},
                Activation::kTanh),
        rng_(kSeed),
        obs_(1, schedule.task->spec().obs_dim),
        sampled_(schedule.task->spec().act_dim) {
    policy_.OrthogonalInit(rng_, std::sqrt(2.0), 0.01);
    env_.Reset(state_);
  }

  void Run(int steps) {
    const TaskSpec& spec = schedule_.task->spec();
    for (int i = 0; i < steps; ++i) {
      if (with_policy_) {
        for (int k = 0; k < spec.obs_dim; ++k) {
          obs_(0, k) = static_cast<float>(state_[k]);
        }
        policy_.Forward(obs_, &ws_);
        for (int j = 0; j < spec.act_dim; ++j) {
          sampled_[j] = ws_.output()(0, j) + 0.5 * rng_.Normal();
        }
        benchmark::DoNotOptimize(sampled_.data());
      }
      const StepResult r = env_.Step(schedule_.actions[t_], state_);
      benchmark::DoNotOptimize(r.reward);
      if (schedule_.reset_after[t_]) env_.Reset(state_);
      t_ = (t_ + 1) % kScheduleSteps;
    }
  }

 private:
  const Schedule& schedule_;
  bool with_policy_;
  Env env_;
  std::vector<double> state_;
  Mlp<float> policy_;
  Rng rng_;
  Mlp<float>::Workspace ws_;
  Mlp<float>::Matrix obs_;
  std::vector<double> sampled_;
  int t_ = 0;
};

void BM_EnvStep(benchmark::State& state, std::string id) {
  const Schedule schedule = MakeSchedule(id);
  RawRunner raw(schedule);
  EnvRunner env(schedule, /*with_policy=*/false);
  EnvRunner actor(schedule, /*with_policy=*/true);
  double seconds[3] = {0, 0, 0};
  int64_t steps = 0;
  int rotation = 0;
  for (auto _ : state) {
    for (int k = 0; k < 3; ++k) {
      const int mode = (rotation + k) % 3;  // Rotated: no mode always first.
      const double start = ThreadCpuSeconds();
      if (mode == 0) raw.Run(kChunk);
      if (mode == 1) env.Run(kChunk);
      if (mode == 2) actor.Run(kChunk);
      seconds[mode] += ThreadCpuSeconds() - start;
    }
    rotation = (rotation + 1) % 3;
    steps += kChunk;
  }
  const int frame_skip = schedule.task->spec().frame_skip;
  state.counters["raw_env_steps_per_s"] = steps / seconds[0];
  state.counters["raw_mj_steps_per_s"] = steps * frame_skip / seconds[0];
  state.counters["env_steps_per_s"] = steps / seconds[1];
  state.counters["actor_steps_per_s"] = steps / seconds[2];
  state.counters["env_over_raw"] = seconds[0] / seconds[1];
  state.counters["actor_over_raw"] = seconds[0] / seconds[2];
}

// Keeps the median of each task's counters for the summary table.
class TableReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      const bool median =
          run.run_type == Run::RT_Aggregate && run.aggregate_name == "median";
      if (run.run_type == Run::RT_Aggregate && !median) continue;
      auto& row = rows_[run.run_name.str()];
      for (const auto& [name, counter] : run.counters) {
        row[name] = counter.value;
      }
    }
  }

  void PrintTable() const {
    std::printf(
        "\n| task | frame_skip | raw mj_step/s | raw env steps/s | env "
        "steps/s | env/raw | actor steps/s | actor/raw |\n"
        "|---|---|---|---|---|---|---|---|\n");
    for (const BuiltinTask& builtin : BuiltinTasks()) {
      const auto it = rows_.find("env_step/" + builtin.file.task.id());
      if (it == rows_.end()) continue;
      // Held: the spec lives in the LoadedTask.
      const std::shared_ptr<const LoadedTask> task =
          *LoadedTask::Load(builtin.file.task.id());
      const TaskSpec& spec = task->spec();
      const auto& r = it->second;
      std::printf(
          "| %s | %d | %.0f | %.0f | %.0f | %.1f %% | %.0f | %.1f %% |\n",
          spec.id.c_str(), spec.frame_skip, r.at("raw_mj_steps_per_s"),
          r.at("raw_env_steps_per_s"), r.at("env_steps_per_s"),
          100.0 * r.at("env_over_raw"), r.at("actor_steps_per_s"),
          100.0 * r.at("actor_over_raw"));
    }
  }

 private:
  std::map<std::string, std::map<std::string, double>> rows_;
};

}  // namespace
}  // namespace shrinkrl

int main(int argc, char** argv) {
  for (const shrinkrl::BuiltinTask& builtin : shrinkrl::BuiltinTasks()) {
    const std::string id = builtin.file.task.id();
    benchmark::RegisterBenchmark(("env_step/" + id).c_str(),
                                 shrinkrl::BM_EnvStep, id);
  }
  // Defaults; flags on the command line come later and override them.
  std::vector<char*> args = {argv[0]};
  std::string defaults[] = {"--benchmark_repetitions=3",
                            "--benchmark_min_time=1",
                            "--benchmark_report_aggregates_only=true"};
  for (std::string& flag : defaults) args.push_back(flag.data());
  for (int i = 1; i < argc; ++i) args.push_back(argv[i]);
  int args_count = static_cast<int>(args.size());
  benchmark::Initialize(&args_count, args.data());
  if (benchmark::ReportUnrecognizedArguments(args_count, args.data())) {
    return 2;
  }
  shrinkrl::TableReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.PrintTable();
  benchmark::Shutdown();
  return 0;
}
