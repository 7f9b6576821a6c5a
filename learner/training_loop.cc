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
#include "learner/learner.h"
#include "learner/live_stats.h"
#include "learner/provenance.h"
#include "learner/run_dir.h"

namespace shrinkrl {

absl::Status CheckSameConfig(const std::string& stored,
                             const TrainConfig& config) {
  TrainConfig same = config;
  const std::vector<std::string> want = absl::StrSplit(stored, '\n');
  for (const std::string& line : want) {
    int64_t steps = 0;
    if (absl::StartsWith(line, "  \"steps\": ") &&
        absl::SimpleAtoi(absl::StripSuffix(line.substr(11), ","), &steps)) {
      same.steps = steps;
    }
  }
  const std::vector<std::string> have =
      absl::StrSplit(ConfigToJson(same), '\n');
  for (size_t i = 0; i < std::max(want.size(), have.size()); ++i) {
    const std::string w = i < want.size() ? want[i] : "";
    const std::string h = i < have.size() ? have[i] : "";
    if (w != h) {
      return absl::FailedPreconditionError(absl::StrCat(
          "--resume: the flags differ from the run's config.json (stored ",
          absl::StripAsciiWhitespace(w), " vs now ",
          absl::StripAsciiWhitespace(h), "); give the run's own flags"));
    }
  }
  return absl::OkStatus();
}

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

const std::vector<std::string>& MetricsColumns() {
  static const auto* columns = new std::vector<std::string>{
      "iteration",       "env_steps",        "wall_s",
      "train_return",    "train_episodes",   "alpha",
      "ell_over_p",      "ell_null_over_p",  "js_c",
      "p_tilde",         "alpha0",           "alpha_low_frac",
      "alpha_high_frac", "rel_change",       "target_dist",
      "imag_steps",      "fallback",         "model_val_loss",
      "approx_kl",       "clip_frac",        "ratio_dev_first",
      "policy_loss",     "value_loss",       "entropy",
      "steps_per_s",     "collect_s",        "update_s",
      "imagine_s",       "model_wait_s",     "stale_steps",
      "policy_lag_mean", "policy_lag_max",   "update_skipped",
      "eval_s",          "prev_checkpoint_s"};
  return *columns;
}

std::string Opt(const std::optional<double>& v) {
  return v ? CsvNumber(*v) : std::string();
}

// Counters of the loop itself, checkpointed with the components.
struct RunnerState {
  int64_t iteration = 0;  // The next iteration to run.
  int64_t env_steps = 0;
  int64_t next_eval = 0;
  int64_t fallbacks = 0;
  double wall_offset_s = 0.0;  // Wall time of earlier processes of the run.
};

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

// Drops CSV rows of iterations after `last` (written after the checkpoint
// a resumed run continues from).
absl::Status TruncateCsv(const std::string& path, int64_t last) {
  ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  std::string kept;
  bool header = true;
  for (absl::string_view line : absl::StrSplit(text, '\n', absl::SkipEmpty())) {
    int64_t iteration = 0;
    const absl::string_view first = line.substr(0, line.find(','));
    if (header || (absl::SimpleAtoi(first, &iteration) && iteration <= last)) {
      absl::StrAppend(&kept, line, "\n");
    }
    header = false;
  }
  return WriteFileAtomically(path, kept);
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

// A model server that does not answer (down, restarting, hung): the loop
// goes on with PPO rather than end the run.
bool Unreachable(const absl::Status& status) {
  return absl::IsUnavailable(status) || absl::IsDeadlineExceeded(status);
}

// The learner's view of a model server outage: said once when it begins
// (with why) and once when the server answers again.
struct ModelOutage {
  bool down = false;

  void Begin(int64_t iteration, const absl::Status& why, std::FILE* progress) {
    if (down) return;
    down = true;
    if (progress == nullptr) return;
    std::fprintf(progress,
                 "iteration %lld: the model server does not answer (%s); "
                 "PPO-MBS falls back to PPO, and checkpoints hold no model "
                 "state, until it does\n",
                 static_cast<long long>(iteration),
                 std::string(why.message()).c_str());
  }
  void End(int64_t iteration, std::FILE* progress) {
    if (!down) return;
    down = false;
    if (progress == nullptr) return;
    std::fprintf(progress, "iteration %lld: the model server answers again\n",
                 static_cast<long long>(iteration));
  }
};

// Imagine; with --mbs-strict, a model still in its first training is waited
// for (polling, a line every 30 s, at most 30 minutes) instead of falling
// back. Without a training in flight there is nothing to wait for.
absl::StatusOr<std::vector<TrajectoryChunk>> ImagineOrWait(
    ModelClient& model, const ImagineRequest& request, bool strict,
    std::FILE* progress) {
  const Clock::time_point start = Clock::now();
  double said = 0.0;
  for (;;) {
    absl::StatusOr<std::vector<TrajectoryChunk>> rollouts =
        model.Imagine(request);
    if (!strict || !absl::IsFailedPrecondition(rollouts.status())) {
      return rollouts;
    }
    ASSIGN_OR_RETURN(const ModelServerStatus status, model.Status());
    if (!status.training_in_flight) return rollouts;
    const double waited = Seconds(start);
    if (waited > 1800.0) {
      return absl::DeadlineExceededError(
          "--mbs-strict: no model after 30 minutes of waiting");
    }
    if (progress != nullptr && waited >= said) {
      std::fprintf(progress,
                   "--mbs-strict: waiting for the first model (%.0f s)\n",
                   waited);
      said += 30.0;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

}  // namespace

absl::StatusOr<int64_t> CheckpointedSteps(const std::string& dir) {
  ASSIGN_OR_RETURN(const proto::Checkpoint c, LatestCheckpoint(dir, nullptr));
  ASSIGN_OR_RETURN(const std::vector<int64_t> words,
                   internal::GetWords(c, "runner", 4));
  return words[1];
}

std::string RunDirectory(const TrainConfig& config) {
  return (std::filesystem::path(config.out) /
          (config.name.empty() ? DefaultRunName(config) : config.name))
      .string();
}

absl::Status RunTraining(const TrainConfig& config,
                         std::shared_ptr<const LoadedTask> task,
                         BatchSource& source, ModelClient* model,
                         std::FILE* progress, LiveTrainingStats* live) {
  RETURN_IF_ERROR(ValidateConfig(config));
  TrainConfig resolved = config;
  resolved.name = config.name.empty() ? DefaultRunName(config) : config.name;
  const std::string dir = RunDirectory(config);
  RETURN_IF_ERROR(PrepareRunDirectory(dir, config.resume));
  // A learner killed while writing a checkpoint leaves its temporary file.
  std::vector<std::string> kinds = {"ckpt"};
  if (model != nullptr) {
    for (std::string& kind : model->CheckpointKinds()) {
      kinds.push_back(std::move(kind));
    }
  }
  for (const std::string& kind : kinds) {
    for (const std::string& f :
         RemoveUnfinishedWrites(dir + "/checkpoints", kind)) {
      if (progress != nullptr) {
        std::fprintf(progress,
                     "removed %s/checkpoints/%s (an unfinished write)\n",
                     dir.c_str(), f.c_str());
      }
    }
  }
  if (config.resume) {
    ASSIGN_OR_RETURN(const std::string stored, ReadFile(dir + "/config.json"));
    RETURN_IF_ERROR(CheckSameConfig(stored, resolved));
  }
  ASSIGN_OR_RETURN(std::unique_ptr<Learner> learner,
                   Learner::Create(resolved, task));

  RunnerState run{.next_eval = config.eval_every_steps};
  if (config.resume) {
    ASSIGN_OR_RETURN(const proto::Checkpoint c,
                     LatestCheckpoint(dir, progress));
    RETURN_IF_ERROR(learner->LoadFrom(c));
    RETURN_IF_ERROR(source.LoadFrom(c));
    ASSIGN_OR_RETURN(const std::vector<int64_t> words,
                     internal::GetWords(c, "runner", 4));
    ASSIGN_OR_RETURN(const std::vector<double> wall,
                     internal::GetDoubles(c, "runner_wall", 1));
    run = {.iteration = words[0] + 1,
           .env_steps = words[1],
           .next_eval = words[2],
           .fallbacks = words[3],
           .wall_offset_s = wall[0]};
    if (model != nullptr) RETURN_IF_ERROR(model->Restore(c));
    RETURN_IF_ERROR(TruncateCsv(dir + "/metrics.csv", words[0]));
    RETURN_IF_ERROR(TruncateCsv(dir + "/eval.csv", words[0]));
    RETURN_IF_ERROR(TruncateCsv(dir + "/inner.csv", words[0]));
    if (progress != nullptr) {
      std::fprintf(progress, "resuming %s after iteration %lld (%lld steps)\n",
                   dir.c_str(), static_cast<long long>(words[0]),
                   static_cast<long long>(run.env_steps));
      std::fflush(progress);
    }
  }
  RETURN_IF_ERROR(
      WriteFileAtomically(dir + "/config.json", ConfigToJson(resolved)));
  RETURN_IF_ERROR(
      WriteFileAtomically(dir + "/provenance.json", ProvenanceJson()));
  ASSIGN_OR_RETURN(auto metrics,
                   CsvWriter::Open(dir + "/metrics.csv", MetricsColumns()));
  ASSIGN_OR_RETURN(
      auto inner,
      CsvWriter::Open(dir + "/inner.csv",
                      {"iteration", "inner_step", "alpha", "ell_over_p",
                       "ell_null_over_p", "alpha0", "rel_change", "target_dist",
                       "approx_kl", "clip_frac", "policy_loss", "value_loss"}));
  ASSIGN_OR_RETURN(
      auto evals,
      CsvWriter::Open(dir + "/eval.csv",
                      {"iteration", "env_steps", "wall_s", "eval_return_mean",
                       "eval_return_std", "episodes"}));

  bool had_model = false;    // A rollout was served in this process.
  bool outage_said = false;  // The current unexpected fallback was logged.
  ModelOutage outage;
  int64_t unexpected_fallbacks = 0;
  int64_t model_transitions = 0;  // The model server's last report.
  double alpha0_sum = 0.0;
  int alpha0_count = 0;
  // Seconds of the last iteration's checkpoint, written after its row: in
  // the next row (prev_checkpoint_s); negative when there was none.
  double prev_checkpoint_s = -1.0;
  const Clock::time_point start = Clock::now();
  const int64_t first_steps = run.env_steps;
  for (; run.env_steps < config.steps; ++run.iteration) {
    const int64_t iteration = run.iteration;
    const PolicySnapshot snapshot = learner->Snapshot();
    const Clock::time_point t0 = Clock::now();
    ASSIGN_OR_RETURN(CollectedBatch collected, source.Collect(snapshot));
    std::vector<TrajectoryChunk> batch = std::move(collected.chunks);
    const double collect_s = Seconds(t0);
    int batch_steps = 0;
    for (const TrajectoryChunk& c : batch) batch_steps += c.length();
    // PPO-MBS forwards the real transitions to the model server, whose
    // scheduled training then runs: in the paper's order (--mbs-start-states
    // current) before imagining, so that the rollouts start from this
    // batch's states with the newest model ready; with `buffer` after the
    // update, the rollouts starting from earlier batches' states.
    const bool forward_first =
        config.mbs_start_states == MbsStartStates::kCurrent;
    std::string model_val_loss;  // For metrics.csv; empty without a model.
    double model_val_number = 0.0;
    double model_s = 0.0;
    const auto forward = [&](const std::vector<TrajectoryChunk>& real) {
      const Clock::time_point t_model = Clock::now();
      absl::Status added = model->AddIteration(iteration, real);
      absl::StatusOr<ModelServerStatus> answer =
          added.ok() ? model->Status() : added;
      model_s = Seconds(t_model);
      if (!answer.ok()) {
        if (!Unreachable(answer.status())) return answer.status();
        outage.Begin(iteration, answer.status(), progress);
        return absl::OkStatus();
      }
      outage.End(iteration, progress);
      const ModelServerStatus& status = *answer;
      // Fewer transitions than it had already reported: a model server
      // restarted (e.g. after kill -9) from an older snapshot, or empty.
      if (status.transitions_added < model_transitions && progress != nullptr) {
        std::fprintf(
            progress,
            "iteration %lld: the model server restarted with less state (it "
            "holds %lld transitions, it had %lld)%s\n",
            static_cast<long long>(iteration),
            static_cast<long long>(status.transitions_added),
            static_cast<long long>(model_transitions),
            status.has_model
                ? absl::StrFormat("; it serves model version %lld",
                                  static_cast<long long>(status.model_version))
                      .c_str()
                : "; PPO-MBS falls back to PPO until it has trained a model "
                  "again");
      }
      model_transitions = status.transitions_added;
      if (status.has_model) {
        model_val_loss = CsvNumber(status.val_loss);
        model_val_number = status.val_loss;
      }
      return absl::OkStatus();
    };
    if (model != nullptr && forward_first) RETURN_IF_ERROR(forward(batch));
    // Imaginary rollouts under this batch's version, once per batch; with
    // no model (or no rollout) the iteration falls back to plain PPO.
    const Clock::time_point t_imagine = Clock::now();
    std::optional<std::vector<TrajectoryChunk>> imagined;
    if (model != nullptr) {
      ImagineRequest request{
          .policy = snapshot,
          .num_steps = config.mbs_imagined_steps,
          .horizon = config.mbs_horizon,
          .seed = Rng(config.seed).Fork(2'000'000 + iteration).Next(),
          .start_from_newest = forward_first ? batch_steps : 0};
      absl::StatusOr<std::vector<TrajectoryChunk>> rollouts =
          outage.down
              ? absl::UnavailableError("the model server does not answer")
              : ImagineOrWait(*model, request, config.mbs_strict, progress);
      if (Unreachable(rollouts.status())) {
        outage.Begin(iteration, rollouts.status(), progress);
      }
      if (rollouts.ok() && !rollouts->empty()) {
        imagined = std::move(*rollouts);
        had_model = true;
        outage_said = false;
      } else if (rollouts.ok() ||
                 absl::IsFailedPrecondition(rollouts.status()) ||
                 absl::IsResourceExhausted(rollouts.status()) ||
                 Unreachable(rollouts.status())) {
        ++run.fallbacks;
        // Until the first model is served, falling back is by design.
        if (had_model) {
          ++unexpected_fallbacks;
          if (!outage_said && progress != nullptr) {
            std::fprintf(
                progress, "iteration %lld: PPO-MBS falls back to PPO: %s\n",
                static_cast<long long>(iteration),
                rollouts.ok()
                    ? "the model server imagined no rollout"
                    : std::string(rollouts.status().message()).c_str());
            outage_said = true;
          }
        }
      } else {
        return rollouts.status();
      }
    }
    const double imagine_s = Seconds(t_imagine);
    std::vector<TrajectoryChunk> real_copy;
    if (model != nullptr && !forward_first) real_copy = batch;
    const Clock::time_point t1 = Clock::now();
    ASSIGN_OR_RETURN(
        const IterationStats stats,
        learner->Update(std::move(batch), imagined ? &*imagined : nullptr));
    const double update_s = Seconds(t1);
    if (model != nullptr && !forward_first) RETURN_IF_ERROR(forward(real_copy));
    run.env_steps += stats.batch_steps;
    if (stats.alpha0) {
      alpha0_sum += *stats.alpha0;
      ++alpha0_count;
    }
    const bool last = run.env_steps >= config.steps;
    std::string eval_text;
    std::optional<double> eval_return;  // For `live`.
    const Clock::time_point t_eval = Clock::now();
    if (config.eval_steps > 0 && (run.env_steps >= run.next_eval || last)) {
      while (run.next_eval <= run.env_steps) {
        run.next_eval += config.eval_every_steps;
      }
      const uint64_t eval_seed =
          Rng(config.seed).Fork(1'000'000 + iteration).Next();
      ASSIGN_OR_RETURN(const EvalResult eval,
                       EvaluatePolicy(task, learner->Snapshot(),
                                      config.eval_steps, eval_seed));
      RETURN_IF_ERROR(evals->Append(
          {absl::StrCat(iteration), absl::StrCat(run.env_steps),
           CsvNumber(run.wall_offset_s + Seconds(start)),
           CsvNumber(eval.return_mean), CsvNumber(eval.return_std),
           absl::StrCat(eval.episodes)}));
      eval_text = absl::StrFormat(" eval %.1f", eval.return_mean);
      eval_return = eval.return_mean;
    }
    const double eval_s = eval_return ? Seconds(t_eval) : 0.0;
    const double wall = run.wall_offset_s + Seconds(start);

    RETURN_IF_ERROR(metrics->Append(
        {absl::StrCat(iteration),
         absl::StrCat(run.env_steps),
         CsvNumber(wall),
         stats.train_episodes > 0 ? CsvNumber(stats.train_return) : "",
         absl::StrCat(stats.train_episodes),
         Opt(stats.alpha),
         Opt(stats.ell_over_p),
         Opt(stats.ell_null_over_p),
         Opt(stats.js_c),
         Opt(stats.p_tilde),
         Opt(stats.alpha0),
         Opt(stats.clamped_low_frac),
         Opt(stats.clamped_high_frac),
         Opt(stats.relative_change),
         Opt(stats.distance),
         absl::StrCat(stats.imagined_steps),
         stats.fallback ? "1" : "0",
         model_val_loss,
         CsvNumber(stats.approx_kl),
         CsvNumber(stats.clip_frac),
         CsvNumber(stats.ratio_dev_first),
         CsvNumber(stats.policy_loss),
         CsvNumber(stats.value_loss),
         CsvNumber(stats.entropy),
         CsvNumber(run.env_steps / std::max(wall, 1e-9)),
         CsvNumber(collect_s),
         CsvNumber(update_s),
         CsvNumber(imagine_s),
         CsvNumber(model_s),
         absl::StrCat(collected.stale_steps),
         CsvNumber(collected.mean_lag),
         absl::StrCat(collected.max_lag),
         stats.skipped ? "1" : "0",
         CsvNumber(eval_s),
         prev_checkpoint_s >= 0.0 ? CsvNumber(prev_checkpoint_s) : ""}));
    if (stats.skipped && progress != nullptr) {
      std::fprintf(progress,
                   "iteration %lld: the update made the policy non-finite; "
                   "it was undone (update_skipped in metrics.csv)\n",
                   static_cast<long long>(iteration));
    }

    for (size_t k = 0; k < stats.inner.size(); ++k) {
      const InnerStepStats& st = stats.inner[k];
      const auto js = [&](double ShrinkStep::*field, bool js_only = false) {
        return st.shrink && (st.shrink->measured || !js_only)
                   ? CsvNumber((*st.shrink).*field)
                   : std::string();
      };
      RETURN_IF_ERROR(inner->Append(
          {absl::StrCat(iteration), absl::StrCat(k), js(&ShrinkStep::alpha),
           js(&ShrinkStep::ell_over_p, true),
           st.shrink ? Opt(st.shrink->ell_null_over_p) : std::string(),
           js(&ShrinkStep::alpha0, true), js(&ShrinkStep::relative_change),
           js(&ShrinkStep::distance), CsvNumber(st.approx_kl),
           CsvNumber(st.clip_frac), CsvNumber(st.policy_loss),
           CsvNumber(st.value_loss)}));
    }
    if (live != nullptr) {
      live->Publish(
          {.iteration = iteration,
           .env_steps = run.env_steps,
           .steps_per_second =
               (run.env_steps - first_steps) / std::max(Seconds(start), 1e-9),
           .train_return = stats.train_episodes > 0
                               ? std::optional<double>(stats.train_return)
                               : std::nullopt,
           .eval_return = eval_return,
           .alpha = stats.alpha,
           .ell_over_p = stats.ell_over_p,
           .ell_null_over_p = stats.ell_null_over_p,
           .model_val_loss = model_val_loss.empty()
                                 ? std::nullopt
                                 : std::optional<double>(model_val_number),
           .fallback = stats.fallback,
           .imagined_steps = stats.imagined_steps,
           .imagine_seconds = imagine_s});
    }

    // Checkpoint: the model server's state first, then the main file,
    // which commits the iteration; the newest kKeep of each are kept.
    prev_checkpoint_s = -1.0;
    if (last || (iteration + 1) % config.checkpoint_every == 0) {
      const Clock::time_point t_checkpoint = Clock::now();
      constexpr size_t kKeep = 3;
      proto::Checkpoint c;
      if (model != nullptr) {
        // While the model server does not answer the run still checkpoints,
        // marked as holding no model state (a resume then keeps the
        // server's own).
        const absl::Status saved = outage.down
                                       ? absl::UnavailableError("no answer")
                                       : model->Save(iteration, &c);
        if (!saved.ok() && !Unreachable(saved)) return saved;
        if (!saved.ok()) {
          outage.Begin(iteration, saved, progress);
          (*c.mutable_blobs())[kNoModelStateBlob] = "1";
        }
      }
      learner->SaveTo(&c);
      source.SaveTo(&c);
      const int64_t words[4] = {iteration, run.env_steps, run.next_eval,
                                run.fallbacks};
      const double wall_now[1] = {run.wall_offset_s + Seconds(start)};
      (*c.mutable_blobs())["runner"] = internal::EncodeWords(words);
      (*c.mutable_blobs())["runner_wall"] = internal::EncodeDoubles(wall_now);
      c.set_iteration(iteration);
      c.set_env_steps(run.env_steps);
      RETURN_IF_ERROR(
          WriteCheckpoint(CheckpointPath(dir, "ckpt", iteration), c));
      PruneCheckpoints(dir + "/checkpoints", "ckpt", kKeep,
                       config.keep_checkpoint_every);
      prev_checkpoint_s = Seconds(t_checkpoint);
    }

    if (progress != nullptr) {
      // Steps per second of this process (a resumed run's earlier wall
      // time is not in it) for the ETA.
      const double rate =
          (run.env_steps - first_steps) / std::max(Seconds(start), 1e-9);
      std::fprintf(
          progress,
          "iter %lld steps %lld/%lld (%.0f/s) return %s alpha %s%s%s%s eta "
          "%s\n",
          static_cast<long long>(iteration),
          static_cast<long long>(run.env_steps),
          static_cast<long long>(config.steps), rate,
          stats.train_episodes > 0
              ? absl::StrFormat("%.1f", stats.train_return).c_str()
              : "-",
          stats.alpha ? absl::StrFormat("%.3f", *stats.alpha).c_str() : "-",
          model_val_loss.empty()
              ? ""
              : absl::StrFormat(" model %.4g", model_val_number).c_str(),
          !stats.fallback ? ""
          : had_model     ? " (MBS fallback)"
                          : " (MBS warm-up)",
          eval_text.c_str(),
          EtaText(config.steps - run.env_steps, rate).c_str());
      std::fflush(progress);
    }
  }
  if (progress != nullptr && alpha0_count > 0 &&
      alpha0_sum / alpha0_count > 0.9) {
    std::fprintf(progress,
                 "warning: mean alpha0 %.3f > 0.9 this process: the shrinkage "
                 "cannot act with this constant (see --js-c)\n",
                 alpha0_sum / alpha0_count);
  }
  if (progress != nullptr && unexpected_fallbacks > 0) {
    std::fprintf(progress,
                 "warning: PPO-MBS fell back to PPO on %lld iterations after "
                 "its first model (%lld in all, with the warm-up)\n",
                 static_cast<long long>(unexpected_fallbacks),
                 static_cast<long long>(run.fallbacks));
  }
  source.Finish();
  return absl::OkStatus();
}

}  // namespace shrinkrl
