#include "learner/live_stats.h"

#include <chrono>
#include <string>

namespace shrinkrl {

void LiveTrainingStats::Publish(const IterationReport& r) {
  absl::MutexLock lock(&mu_);
  TrainingState& s = state_;
  any_ = true;
  s.iterations = r.iteration + 1;
  s.env_steps = r.env_steps;
  s.steps_per_second = r.steps_per_second;
  for (auto [field, value] :
       {std::pair{&s.train_return, &r.train_return},
        std::pair{&s.eval_return, &r.eval_return},
        std::pair{&s.alpha, &r.alpha}, std::pair{&s.ell_over_p, &r.ell_over_p},
        std::pair{&s.ell_null_over_p, &r.ell_null_over_p},
        std::pair{&s.model_val_loss, &r.model_val_loss}}) {
    if (value->has_value()) *field = *value;
  }
  if (r.fallback) ++s.fallbacks;
  s.imagined_steps += r.imagined_steps;
  if (r.imagined_steps > 0 && r.imagine_seconds > 0) {
    s.imagined_steps_per_second = r.imagined_steps / r.imagine_seconds;
  }
}

std::optional<TrainingState> LiveTrainingStats::Read() const {
  absl::MutexLock lock(&mu_);
  if (!any_) return std::nullopt;
  return state_;
}

void AddTrainingMetrics(metrics::Registry* registry,
                        const LiveTrainingStats* stats) {
  using S = TrainingState;
  using Value = std::optional<double>;
  constexpr metrics::Type kCounter = metrics::Type::kCounter;
  constexpr metrics::Type kGauge = metrics::Type::kGauge;
  metrics::AddFields<S>(
      registry, [stats] { return stats->Read(); },
      {{kGauge, "shrinkrl_learner_iteration", "Iterations of the run finished.",
        [](const S& s) -> Value { return s.iterations; }},
       {kCounter, "shrinkrl_learner_env_steps_total",
        "Environment steps of the run's finished batches.",
        [](const S& s) -> Value { return s.env_steps; }},
       {kGauge, "shrinkrl_learner_steps_per_second",
        "Environment steps per second of this process (as the progress "
        "line).",
        [](const S& s) -> Value { return s.steps_per_second; }},
       {kGauge, "shrinkrl_learner_train_return",
        "Mean return of the training episodes of the newest iteration that "
        "finished any.",
        [](const S& s) { return s.train_return; }},
       {kGauge, "shrinkrl_learner_eval_return",
        "Mean return of the newest evaluation.",
        [](const S& s) { return s.eval_return; }},
       {kGauge, "shrinkrl_learner_alpha",
        "The shrinkage weight alpha+ of the newest update (PPO-STS, "
        "PPO-MBS).",
        [](const S& s) { return s.alpha; }},
       {kGauge, "shrinkrl_learner_ell_over_p",
        "The estimated ell/p of the newest update (PPO-STS, PPO-MBS).",
        [](const S& s) { return s.ell_over_p; }},
       {kGauge, "shrinkrl_learner_ell_null_over_p",
        "The cross-fitted null ell_null/p of the newest update (PPO-STS, "
        "PPO-MBS): what an exact target's ell/p should be.",
        [](const S& s) { return s.ell_null_over_p; }},
       {kGauge, "shrinkrl_learner_model_val_loss",
        "Validation loss of the model server's served model (PPO-MBS).",
        [](const S& s) { return s.model_val_loss; }},
       {kCounter, "shrinkrl_learner_mbs_fallbacks_total",
        "Iterations this process where PPO-MBS fell back to PPO.",
        [](const S& s) -> Value { return s.fallbacks; }},
       {kCounter, "shrinkrl_learner_imagined_steps_total",
        "Imagined steps trained on by this process (PPO-MBS).",
        [](const S& s) -> Value { return s.imagined_steps; }},
       {kGauge, "shrinkrl_learner_imagined_steps_per_second",
        "Imagined steps per second of the newest imagining (PPO-MBS).",
        [](const S& s) -> Value { return s.imagined_steps_per_second; }}});
}

TimedModelClient::TimedModelClient(ModelClient* inner) : inner_(inner) {}

template <typename F>
auto TimedModelClient::Timed(Method method, F call) {
  const auto start = std::chrono::steady_clock::now();
  auto result = call();
  seconds_[method].Observe(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count());
  return result;
}

absl::StatusOr<std::vector<TrajectoryChunk>> TimedModelClient::Imagine(
    const ImagineRequest& request) {
  return Timed(kImagine, [&] { return inner_->Imagine(request); });
}

absl::Status TimedModelClient::AddIteration(
    int64_t iteration, const std::vector<TrajectoryChunk>& chunks) {
  return Timed(kAddIteration,
               [&] { return inner_->AddIteration(iteration, chunks); });
}

absl::StatusOr<ModelServerStatus> TimedModelClient::Status() {
  return Timed(kStatus, [&] { return inner_->Status(); });
}

absl::Status TimedModelClient::Save(int64_t iteration,
                                    proto::Checkpoint* main) {
  return Timed(kSave, [&] { return inner_->Save(iteration, main); });
}

absl::Status TimedModelClient::Restore(const proto::Checkpoint& main) {
  return Timed(kRestore, [&] { return inner_->Restore(main); });
}

void TimedModelClient::AddMetrics(metrics::Registry* registry) const {
  registry->Add(
      "shrinkrl_learner_model_server_call_seconds", metrics::Type::kHistogram,
      "Wall time of the learner's calls to the model server, by "
      "method (retries and waits inside a call included).",
      [this](metrics::SampleSink& sink) {
        static constexpr const char* kNames[kMethods] = {
            "Imagine", "AddIteration", "Status", "Save", "Restore"};
        for (int m = 0; m < kMethods; ++m) {
          sink.AddHistogram({{"method", kNames[m]}}, seconds_[m].Read());
        }
      });
}

}  // namespace shrinkrl
