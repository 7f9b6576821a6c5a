#include "learner/training_loop.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <thread>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "actor/evaluate.h"
#include "common/checkpoint.h"
#include "common/file_util.h"
#include "common/state_codec.h"
#include "common/status_macros.h"
#include "common/wire.h"
#include "learner/evaluator.h"
#include "learner/learner.h"
#include "learner/live_stats.h"
#include "learner/mbs_data_path.h"
#include "learner/provenance.h"
#include "learner/run_dir.h"
#include "learner/run_log.h"

namespace shrinkrl {

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// The loop's own counters, checkpointed as a proto::RunnerState beside the
// checkpoint's iteration and env_steps.
struct RunnerState {
  int64_t iteration = 0;  // The next iteration to run.
  int64_t env_steps = 0;
  int64_t next_eval = 0;
  int64_t fallbacks = 0;
  double wall_offset_s = 0.0;  // Wall time of earlier processes of the run.
  // Submitted evaluations not yet in eval.csv, in order.
  std::vector<EvalJob> pending_evals;
};

std::vector<EvalJob> PendingEvalsOf(const proto::RunnerState& runner) {
  std::vector<EvalJob> jobs;
  for (const proto::PendingEval& p : runner.pending_evals()) {
    jobs.push_back({.iteration = p.iteration(),
                    .env_steps = p.env_steps(),
                    .seed = p.seed(),
                    .policy = FromProto(p.policy())});
  }
  return jobs;
}

void SetPendingEvals(const std::vector<EvalJob>& jobs,
                     proto::RunnerState* runner) {
  for (const EvalJob& job : jobs) {
    proto::PendingEval& p = *runner->add_pending_evals();
    p.set_iteration(job.iteration);
    p.set_env_steps(job.env_steps);
    p.set_seed(job.seed);
    ToProto(job.policy, p.mutable_policy());
  }
}

// The counters a main checkpoint holds: its RunnerState, or the blobs that
// commit ccfa45b and earlier ones wrote instead.
absl::StatusOr<RunnerState> RunnerStateOf(const proto::Checkpoint& c) {
  if (c.has_runner()) {
    return RunnerState{.iteration = c.iteration() + 1,
                       .env_steps = c.env_steps(),
                       .next_eval = c.runner().next_eval(),
                       .fallbacks = c.runner().fallbacks(),
                       .wall_offset_s = c.runner().wall_s(),
                       .pending_evals = PendingEvalsOf(c.runner())};
  }
  ASSIGN_OR_RETURN(const std::vector<int64_t> words,
                   internal::GetWords(c, "runner", 4));
  ASSIGN_OR_RETURN(const std::vector<double> wall,
                   internal::GetDoubles(c, "runner_wall", 1));
  return RunnerState{.iteration = words[0] + 1,
                     .env_steps = words[1],
                     .next_eval = words[2],
                     .fallbacks = words[3],
                     .wall_offset_s = wall[0],
                     .pending_evals = {}};
}

// The newest readable main checkpoint of the run, or NOT_FOUND. Each
// newer one that cannot be read (truncated, corrupted) is named on
// `progress` (may be null) with why.
absl::StatusOr<proto::Checkpoint> LatestCheckpoint(const std::string& dir,
                                                   std::FILE* progress) {
  std::string errors;
  for (const std::string& path : MainCheckpoints(dir)) {
    absl::StatusOr<proto::Checkpoint> c = ReadCheckpoint(path);
    if (c.ok()) return c;
    if (progress != nullptr) {
      std::fprintf(progress, "--resume: skipped %s: %s\n", path.c_str(),
                   std::string(c.status().message()).c_str());
    }
    absl::StrAppend(&errors, "; ", c.status().message());
  }
  return absl::NotFoundError(absl::StrCat(
      "--resume: no readable checkpoint in '", dir, "/checkpoints'", errors));
}

// "1h02m", "3m05s", "42s"; "-" before a rate is known.
std::string EtaText(int64_t steps_left, double rate) {
  if (rate <= 0.0) return "-";
  const int64_t s =
      static_cast<int64_t>(std::max<int64_t>(steps_left, 0) / rate);
  if (s >= 3600) return absl::StrFormat("%dh%02dm", s / 3600, s % 3600 / 60);
  if (s >= 60) return absl::StrFormat("%dm%02ds", s / 60, s % 60);
  return absl::StrFormat("%ds", s);
}

// One process's part of a run: the run directory, the learner, the loop's
// counters and logs, and the steps of an iteration.
class TrainingRun {
 public:
  // Prepares (or, with config.resume(), resumes) the run directory.
  static absl::StatusOr<std::unique_ptr<TrainingRun>> Start(
      const TrainConfig& config, std::shared_ptr<const LoadedTask> task,
      BatchSource& source, ModelClient* model, std::FILE* progress,
      LiveTrainingStats* live, EvalRecorder recorder);

  bool Done() const { return state_.env_steps >= config_.steps(); }
  // Collects, imagines (PPO-MBS), updates, evaluates, logs and
  // checkpoints one iteration.
  absl::Status Iterate();
  // The end-of-run warnings; tells the source the run is over.
  void Finish();

 private:
  TrainingRun(const TrainConfig& config, std::shared_ptr<const LoadedTask> task,
              BatchSource& source, ModelClient* model, std::FILE* progress,
              LiveTrainingStats* live)
      : config_(config),
        task_(std::move(task)),
        source_(source),
        model_(model),
        progress_(progress),
        live_(live),
        dir_(RunDirectory(config)) {
    if (model != nullptr) {
      mbs_ = std::make_unique<MbsDataPath>(config_, model, progress);
    }
  }

  // Removes what a process killed mid-write left, checks the stored
  // config.json and restores every component from the newest checkpoint.
  absl::Status Resume();
  // Submits the new policy's evaluation when the period or the run's end
  // has come; returns the seconds it waited for the evaluator.
  double MaybeEvaluate(int64_t iteration, bool last);
  // Appends the finished evaluations to eval.csv (with `last`, all of them,
  // waiting); the newest's return, if any, and the seconds waited.
  absl::StatusOr<std::optional<double>> WriteFinishedEvals(bool last,
                                                           double* waited);
  // The model server's state, then the main file, which commits the
  // iteration; the newest three of each are kept. Its seconds, or nullopt
  // when the period says none.
  absl::StatusOr<std::optional<double>> MaybeCheckpoint(int64_t iteration,
                                                        bool last);
  void Publish(const IterationRow& row, std::optional<double> eval_return);
  void PrintProgress(const IterationRow& row,
                     std::optional<double> eval_return);
  double WallSeconds() const { return state_.wall_offset_s + Seconds(start_); }
  double Rate() const {
    return (state_.env_steps - first_steps_) / std::max(Seconds(start_), 1e-9);
  }

  const TrainConfig config_;  // Resolved: its name set.
  const std::shared_ptr<const LoadedTask> task_;
  BatchSource& source_;
  ModelClient* const model_;  // Null unless PPO-MBS.
  std::FILE* const progress_;
  LiveTrainingStats* const live_;
  const std::string dir_;
  std::unique_ptr<Learner> learner_;
  std::unique_ptr<MbsDataPath> mbs_;  // With model_.
  std::unique_ptr<RunLog> log_;
  std::unique_ptr<BackgroundEvaluator> evaluator_;  // When eval_steps > 0.
  RunnerState state_;
  Clock::time_point start_;
  int64_t first_steps_ = 0;  // Of this process.
  double alpha0_sum_ = 0.0;
  int alpha0_count_ = 0;
  // The last iteration's checkpoint, written after its row: in the next.
  std::optional<double> prev_checkpoint_s_;
};

absl::StatusOr<std::unique_ptr<TrainingRun>> TrainingRun::Start(
    const TrainConfig& config, std::shared_ptr<const LoadedTask> task,
    BatchSource& source, ModelClient* model, std::FILE* progress,
    LiveTrainingStats* live, EvalRecorder recorder) {
  RETURN_IF_ERROR(ValidateConfig(config));
  TrainConfig resolved = config;
  resolved.set_name(config.name().empty() ? DefaultRunName(config)
                                          : config.name());
  resolved.set_task_hash(task->spec_hash());
  std::unique_ptr<TrainingRun> run(
      new TrainingRun(resolved, task, source, model, progress, live));
  RETURN_IF_ERROR(PrepareRunDirectory(run->dir_, config.resume()));
  RETURN_IF_ERROR(run->Resume());
  const std::string& dir = run->dir_;
  RETURN_IF_ERROR(
      WriteFileAtomically(dir + "/config.json", ConfigToJson(resolved)));
  RETURN_IF_ERROR(
      WriteFileAtomically(dir + "/provenance.json",
                          ProvenanceJson(task->spec().id, task->spec_hash())));
  std::optional<RunLog::ResumePoint> resumed;
  if (config.resume()) {
    const std::vector<EvalJob>& pending = run->state_.pending_evals;
    resumed = {.iteration = run->state_.iteration - 1,
               .first_pending_eval = pending.empty()
                                         ? std::nullopt
                                         : std::optional(pending[0].iteration)};
  }
  ASSIGN_OR_RETURN(run->log_, RunLog::Open(dir, resumed));
  if (resolved.eval_steps() > 0) {
    run->evaluator_ = std::make_unique<BackgroundEvaluator>(
        task, resolved.eval_steps(), 2, std::move(recorder));
    for (EvalJob& job : run->state_.pending_evals) {
      run->evaluator_->Submit(std::move(job));
    }
  }
  run->state_.pending_evals.clear();
  run->start_ = Clock::now();
  run->first_steps_ = run->state_.env_steps;
  return run;
}

absl::Status TrainingRun::Resume() {
  // A process killed while writing a checkpoint leaves its temporary file.
  std::vector<std::string> kinds = {"ckpt"};
  if (model_ != nullptr) {
    for (std::string& kind : model_->CheckpointKinds()) {
      kinds.push_back(std::move(kind));
    }
  }
  for (const std::string& kind : kinds) {
    for (const std::string& f :
         RemoveUnfinishedWrites(dir_ + "/checkpoints", kind)) {
      if (progress_ != nullptr) {
        std::fprintf(progress_,
                     "removed %s/checkpoints/%s (an unfinished write)\n",
                     dir_.c_str(), f.c_str());
      }
    }
  }
  if (config_.resume()) {
    ASSIGN_OR_RETURN(const std::string stored, ReadFile(dir_ + "/config.json"));
    RETURN_IF_ERROR(CheckSameConfig(stored, config_));
  }
  ASSIGN_OR_RETURN(learner_, Learner::Create(config_, task_));
  state_ = RunnerState();
  state_.next_eval = config_.eval_every_steps();
  if (!config_.resume()) return absl::OkStatus();
  ASSIGN_OR_RETURN(const proto::Checkpoint c,
                   LatestCheckpoint(dir_, progress_));
  RETURN_IF_ERROR(learner_->LoadFrom(c));
  RETURN_IF_ERROR(source_.LoadFrom(c));
  ASSIGN_OR_RETURN(state_, RunnerStateOf(c));
  if (model_ != nullptr) RETURN_IF_ERROR(model_->Restore(c));
  if (progress_ != nullptr) {
    std::fprintf(progress_, "resuming %s after iteration %lld (%lld steps)\n",
                 dir_.c_str(), static_cast<long long>(state_.iteration - 1),
                 static_cast<long long>(state_.env_steps));
    std::fflush(progress_);
  }
  return absl::OkStatus();
}

absl::Status TrainingRun::Iterate() {
  const int64_t iteration = state_.iteration;
  const PolicySnapshot snapshot = learner_->Snapshot();
  Clock::time_point t = Clock::now();
  ASSIGN_OR_RETURN(CollectedBatch collected, source_.Collect(snapshot));
  IterationRow row;
  row.iteration = iteration;
  row.batch = &collected;
  row.collect_s = Seconds(t);
  row.prev_checkpoint_s = prev_checkpoint_s_;
  std::optional<std::vector<TrajectoryChunk>> imagined;
  if (mbs_ != nullptr) {
    ASSIGN_OR_RETURN(imagined,
                     mbs_->BeforeUpdate(iteration, snapshot, collected.chunks,
                                        &state_.fallbacks));
  }
  t = Clock::now();
  ASSIGN_OR_RETURN(const IterationStats stats,
                   learner_->Update(std::move(collected.chunks),
                                    imagined ? &*imagined : nullptr));
  row.update_s = Seconds(t);
  if (mbs_ != nullptr) {
    RETURN_IF_ERROR(mbs_->AfterUpdate(iteration));
    row.model_val_loss = mbs_->model_val_loss();
    row.model_wait_s = mbs_->forward_s();
    row.imagine_s = mbs_->imagine_s();
  }
  row.stats = &stats;
  state_.env_steps += stats.batch_steps;
  row.env_steps = state_.env_steps;
  if (stats.alpha0) {
    alpha0_sum_ += *stats.alpha0;
    ++alpha0_count_;
  }
  const bool last = Done();
  row.eval_s = MaybeEvaluate(iteration, last);
  double eval_wait_s = 0.0;
  ASSIGN_OR_RETURN(const std::optional<double> eval_return,
                   WriteFinishedEvals(last, &eval_wait_s));
  row.eval_s += eval_wait_s;
  row.wall_s = WallSeconds();
  RETURN_IF_ERROR(log_->AppendIteration(row));
  if (stats.skipped && progress_ != nullptr) {
    std::fprintf(progress_,
                 "iteration %lld: the update made the policy non-finite; "
                 "it was undone (update_skipped in metrics.csv)\n",
                 static_cast<long long>(iteration));
  }
  Publish(row, eval_return);
  ASSIGN_OR_RETURN(prev_checkpoint_s_, MaybeCheckpoint(iteration, last));
  PrintProgress(row, eval_return);
  ++state_.iteration;
  return absl::OkStatus();
}

double TrainingRun::MaybeEvaluate(int64_t iteration, bool last) {
  if (evaluator_ == nullptr || (state_.env_steps < state_.next_eval && !last)) {
    return 0.0;
  }
  while (state_.next_eval <= state_.env_steps) {
    state_.next_eval += config_.eval_every_steps();
  }
  return evaluator_->Submit(
      {.iteration = iteration,
       .env_steps = state_.env_steps,
       .seed = Rng(config_.seed()).Fork(1'000'000 + iteration).Next(),
       .policy = learner_->Snapshot()});
}

absl::StatusOr<std::optional<double>> TrainingRun::WriteFinishedEvals(
    bool last, double* waited) {
  *waited = 0.0;
  if (evaluator_ == nullptr) return std::nullopt;
  std::optional<double> newest;
  for (FinishedEval& f : evaluator_->Take(last, waited)) {
    if (!f.result.ok()) {
      return absl::Status(
          f.result.status().code(),
          absl::StrCat("evaluation of iteration ", f.job.iteration, ": ",
                       f.result.status().message()));
    }
    RETURN_IF_ERROR(log_->AppendEval({.iteration = f.job.iteration,
                                      .env_steps = f.job.env_steps,
                                      .wall_s = WallSeconds(),
                                      .eval = *f.result}));
    newest = f.result->return_mean;
  }
  return newest;
}

absl::StatusOr<std::optional<double>> TrainingRun::MaybeCheckpoint(
    int64_t iteration, bool last) {
  if (!last && (iteration + 1) % config_.checkpoint_every() != 0) {
    return std::nullopt;
  }
  const Clock::time_point start = Clock::now();
  constexpr size_t kKeep = 3;
  proto::Checkpoint c;
  if (mbs_ != nullptr) RETURN_IF_ERROR(mbs_->Save(iteration, &c));
  learner_->SaveTo(&c);
  source_.SaveTo(&c);
  c.set_iteration(iteration);
  c.set_env_steps(state_.env_steps);
  proto::RunnerState& runner = *c.mutable_runner();
  runner.set_next_eval(state_.next_eval);
  runner.set_fallbacks(state_.fallbacks);
  runner.set_wall_s(WallSeconds());
  if (evaluator_ != nullptr) SetPendingEvals(evaluator_->NotTaken(), &runner);
  RETURN_IF_ERROR(WriteCheckpoint(CheckpointPath(dir_, "ckpt", iteration), c));
  PruneCheckpoints(dir_ + "/checkpoints", "ckpt", kKeep,
                   config_.keep_checkpoint_every());
  return Seconds(start);
}

void TrainingRun::Publish(const IterationRow& row,
                          std::optional<double> eval_return) {
  if (live_ == nullptr) return;
  const IterationStats& stats = *row.stats;
  live_->Publish(
      {.iteration = row.iteration,
       .env_steps = row.env_steps,
       .steps_per_second = Rate(),
       .train_return = stats.train_episodes > 0
                           ? std::optional<double>(stats.train_return)
                           : std::nullopt,
       .eval_return = eval_return,
       .alpha = stats.alpha,
       .ell_over_p = stats.ell_over_p,
       .ell_null_over_p = stats.ell_null_over_p,
       .model_val_loss = row.model_val_loss,
       .fallback = stats.fallback,
       .imagined_steps = stats.imagined_steps,
       .imagine_seconds = row.imagine_s});
}

void TrainingRun::PrintProgress(const IterationRow& row,
                                std::optional<double> eval_return) {
  if (progress_ == nullptr) return;
  const IterationStats& stats = *row.stats;
  // Steps per second of this process (a resumed run's earlier wall time is
  // not in it) for the ETA.
  const double rate = Rate();
  const bool had_model = mbs_ != nullptr && mbs_->had_model();
  std::fprintf(
      progress_,
      "iter %lld steps %lld/%lld (%.0f/s) return %s alpha %s%s%s%s eta %s\n",
      static_cast<long long>(row.iteration),
      static_cast<long long>(row.env_steps),
      static_cast<long long>(config_.steps()), rate,
      stats.train_episodes > 0
          ? absl::StrFormat("%.1f", stats.train_return).c_str()
          : "-",
      stats.alpha ? absl::StrFormat("%.3f", *stats.alpha).c_str() : "-",
      row.model_val_loss
          ? absl::StrFormat(" model %.4g", *row.model_val_loss).c_str()
          : "",
      !stats.fallback ? ""
      : had_model     ? " (MBS fallback)"
                      : " (MBS warm-up)",
      eval_return ? absl::StrFormat(" eval %.1f", *eval_return).c_str() : "",
      EtaText(config_.steps() - row.env_steps, rate).c_str());
  std::fflush(progress_);
}

void TrainingRun::Finish() {
  if (progress_ != nullptr && alpha0_count_ > 0 &&
      alpha0_sum_ / alpha0_count_ > 0.9) {
    std::fprintf(progress_,
                 "warning: mean alpha0 %.3f > 0.9 this process: the shrinkage "
                 "cannot act with this constant (see --js-c)\n",
                 alpha0_sum_ / alpha0_count_);
  }
  if (progress_ != nullptr && mbs_ != nullptr &&
      mbs_->unexpected_fallbacks() > 0) {
    std::fprintf(progress_,
                 "warning: PPO-MBS fell back to PPO on %lld iterations after "
                 "its first model (%lld in all, with the warm-up)\n",
                 static_cast<long long>(mbs_->unexpected_fallbacks()),
                 static_cast<long long>(state_.fallbacks));
  }
  source_.Finish();
}

}  // namespace

absl::StatusOr<int64_t> CheckpointedSteps(const std::string& dir) {
  ASSIGN_OR_RETURN(const proto::Checkpoint c, LatestCheckpoint(dir, nullptr));
  ASSIGN_OR_RETURN(const RunnerState state, RunnerStateOf(c));
  return state.env_steps;
}

std::string RunDirectory(const TrainConfig& config) {
  return (std::filesystem::path(config.out()) /
          (config.name().empty() ? DefaultRunName(config) : config.name()))
      .string();
}

absl::Status RunTraining(const TrainConfig& config,
                         std::shared_ptr<const LoadedTask> task,
                         BatchSource& source, ModelClient* model,
                         std::FILE* progress, LiveTrainingStats* live,
                         EvalRecorder recorder) {
  ASSIGN_OR_RETURN(std::unique_ptr<TrainingRun> run,
                   TrainingRun::Start(config, std::move(task), source, model,
                                      progress, live, std::move(recorder)));
  while (!run->Done()) RETURN_IF_ERROR(run->Iterate());
  run->Finish();
  return absl::OkStatus();
}

}  // namespace shrinkrl
