#include "learner/mbs_data_path.h"

#include <chrono>
#include <string>
#include <thread>
#include <utility>

#include "absl/strings/str_format.h"
#include "common/random.h"
#include "common/status_macros.h"

namespace shrinkrl {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

// A model server that does not answer (down, restarting, hung): the loop
// goes on with PPO rather than end the run.
bool Unreachable(const absl::Status& status) {
  return absl::IsUnavailable(status) || absl::IsDeadlineExceeded(status);
}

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

MbsDataPath::MbsDataPath(const TrainConfig& config, ModelClient* model,
                         std::FILE* progress)
    : config_(config),
      model_(model),
      progress_(progress),
      forward_first_(config.mbs_start_states() == TrainConfig::current) {}

void MbsDataPath::OutageBegins(int64_t iteration, const absl::Status& why) {
  if (down_) return;
  down_ = true;
  if (progress_ == nullptr) return;
  std::fprintf(progress_,
               "iteration %lld: the model server does not answer (%s); "
               "PPO-MBS falls back to PPO, and checkpoints hold no model "
               "state, until it does\n",
               static_cast<long long>(iteration),
               std::string(why.message()).c_str());
}

void MbsDataPath::OutageEnds(int64_t iteration) {
  if (!down_) return;
  down_ = false;
  if (progress_ == nullptr) return;
  std::fprintf(progress_, "iteration %lld: the model server answers again\n",
               static_cast<long long>(iteration));
}

absl::Status MbsDataPath::Forward(int64_t iteration,
                                  const std::vector<TrajectoryChunk>& real) {
  const Clock::time_point start = Clock::now();
  absl::Status added = model_->AddIteration(iteration, real);
  absl::StatusOr<ModelServerStatus> answer =
      added.ok() ? model_->Status() : added;
  forward_s_ = Seconds(start);
  if (!answer.ok()) {
    if (!Unreachable(answer.status())) return answer.status();
    OutageBegins(iteration, answer.status());
    return absl::OkStatus();
  }
  OutageEnds(iteration);
  const ModelServerStatus& status = *answer;
  // Fewer transitions than it had already reported: a model server
  // restarted (e.g. after kill -9) from an older snapshot, or empty.
  if (status.transitions_added < transitions_ && progress_ != nullptr) {
    std::fprintf(
        progress_,
        "iteration %lld: the model server restarted with less state (it "
        "holds %lld transitions, it had %lld)%s\n",
        static_cast<long long>(iteration),
        static_cast<long long>(status.transitions_added),
        static_cast<long long>(transitions_),
        status.has_model
            ? absl::StrFormat("; it serves model version %lld",
                              static_cast<long long>(status.model_version))
                  .c_str()
            : "; PPO-MBS falls back to PPO until it has trained a model "
              "again");
  }
  transitions_ = status.transitions_added;
  if (status.has_model) model_val_loss_ = status.val_loss;
  return absl::OkStatus();
}

absl::StatusOr<std::optional<std::vector<TrajectoryChunk>>>
MbsDataPath::BeforeUpdate(int64_t iteration, const PolicySnapshot& snapshot,
                          const std::vector<TrajectoryChunk>& batch,
                          int64_t* fallbacks) {
  model_val_loss_.reset();
  forward_s_ = 0.0;
  int batch_steps = 0;
  for (const TrajectoryChunk& c : batch) batch_steps += c.length();
  if (forward_first_) {
    RETURN_IF_ERROR(Forward(iteration, batch));
  } else {
    held_ = batch;
  }
  // Imaginary rollouts under this batch's version, once per batch.
  const Clock::time_point start = Clock::now();
  const ImagineRequest request{
      .policy = snapshot,
      .num_steps = config_.mbs_imagined_steps(),
      .horizon = config_.mbs_horizon(),
      .seed = Rng(config_.seed()).Fork(2'000'000 + iteration).Next(),
      .start_from_newest = forward_first_ ? batch_steps : 0};
  absl::StatusOr<std::vector<TrajectoryChunk>> rollouts =
      down_ ? absl::UnavailableError("the model server does not answer")
            : ImagineOrWait(*model_, request, config_.mbs_strict(), progress_);
  imagine_s_ = Seconds(start);
  if (Unreachable(rollouts.status())) {
    OutageBegins(iteration, rollouts.status());
  }
  if (rollouts.ok() && !rollouts->empty()) {
    had_model_ = true;
    fallback_said_ = false;
    return std::move(*rollouts);
  }
  if (!rollouts.ok() && !absl::IsFailedPrecondition(rollouts.status()) &&
      !absl::IsResourceExhausted(rollouts.status()) &&
      !Unreachable(rollouts.status())) {
    return rollouts.status();
  }
  ++*fallbacks;
  // Until the first model is served, falling back is by design.
  if (had_model_) {
    ++unexpected_fallbacks_;
    if (!fallback_said_ && progress_ != nullptr) {
      std::fprintf(progress_, "iteration %lld: PPO-MBS falls back to PPO: %s\n",
                   static_cast<long long>(iteration),
                   rollouts.ok()
                       ? "the model server imagined no rollout"
                       : std::string(rollouts.status().message()).c_str());
      fallback_said_ = true;
    }
  }
  return std::nullopt;
}

absl::Status MbsDataPath::AfterUpdate(int64_t iteration) {
  if (forward_first_) return absl::OkStatus();
  const std::vector<TrajectoryChunk> real = std::move(held_);
  held_.clear();
  return Forward(iteration, real);
}

absl::Status MbsDataPath::Save(int64_t iteration, proto::Checkpoint* main) {
  // While the model server does not answer the run still checkpoints,
  // marked as holding no model state (a resume then keeps the server's own).
  const absl::Status saved = down_ ? absl::UnavailableError("no answer")
                                   : model_->Save(iteration, main);
  if (!saved.ok() && !Unreachable(saved)) return saved;
  if (!saved.ok()) {
    OutageBegins(iteration, saved);
    main->mutable_model_server()->set_not_answering(true);
  }
  return absl::OkStatus();
}

}  // namespace shrinkrl
