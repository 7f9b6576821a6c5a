#include "learner/in_process.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "actor/actor_core.h"
#include "actor/evaluate.h"
#include "common/checkpoint.h"
#include "common/file_util.h"
#include "common/status_macros.h"
#include "learner/learner.h"
#include "learner/run_dir.h"
#include "model_server/model_server.h"

namespace shrinkrl {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

const std::vector<std::string>& MetricsColumns() {
  static const auto* columns = new std::vector<std::string>{
      "iteration",      "env_steps",   "wall_s",         "train_return",
      "train_episodes", "alpha",       "ell_over_p",     "js_c",
      "p_tilde",        "alpha0",      "alpha_low_frac", "alpha_high_frac",
      "rel_change",     "target_dist", "imag_steps",     "fallback",
      "model_val_loss", "approx_kl",   "clip_frac",      "ratio_dev_first",
      "policy_loss",    "value_loss",  "entropy",        "steps_per_s",
      "collect_s",      "update_s",    "imagine_s",      "model_wait_s"};
  return *columns;
}

std::string Opt(const std::optional<double>& v) {
  return v ? CsvNumber(*v) : std::string();
}

}  // namespace

absl::Status RunInProcess(const TrainConfig& config, std::FILE* progress) {
  RETURN_IF_ERROR(ValidateConfig(config));
  ASSIGN_OR_RETURN(std::shared_ptr<const LoadedTask> task,
                   LoadedTask::Load(config.env));
  const std::string name =
      config.name.empty() ? DefaultRunName(config) : config.name;
  const std::string dir = (std::filesystem::path(config.out) / name).string();
  if (config.resume) {
    return absl::UnimplementedError(
        "--resume is not implemented yet for --in-process runs");
  }
  RETURN_IF_ERROR(PrepareRunDirectory(dir, config.resume));
  TrainConfig resolved = config;
  resolved.name = name;
  RETURN_IF_ERROR(
      WriteFileAtomically(dir + "/config.json", ConfigToJson(resolved)));
  ASSIGN_OR_RETURN(auto metrics,
                   CsvWriter::Open(dir + "/metrics.csv", MetricsColumns()));
  ASSIGN_OR_RETURN(
      auto evals,
      CsvWriter::Open(dir + "/eval.csv",
                      {"iteration", "env_steps", "wall_s", "eval_return_mean",
                       "eval_return_std", "episodes"}));
  ASSIGN_OR_RETURN(std::unique_ptr<Learner> learner,
                   Learner::Create(resolved, task));

  // The model server runs in sync mode here, so the run is deterministic.
  std::unique_ptr<ModelServer> model_server;
  if (config.algo == Algo::kPpoMbs) {
    ModelServerOptions options;
    options.sync_model = true;
    options.seed = Rng(config.seed).Fork(0x5E4).Next();
    ASSIGN_OR_RETURN(model_server, ModelServer::Create(task, options));
  }
  bool fallback_said = false;
  int fallbacks = 0;

  std::vector<std::unique_ptr<ActorCore>> actors;
  for (int a = 0; a < config.actors; ++a) {
    actors.push_back(std::make_unique<ActorCore>(
        task, ActorOptions{.actor_id = a,
                           .num_envs = config.envs_per_actor,
                           .seed = config.seed,
                           .reset_noise_scale = config.reset_noise,
                           .chunk_length = config.chunk_length}));
  }
  // Flow control of DESIGN.md §4: each actor's quota per version.
  const int per_actor =
      (config.batch_steps + config.actors - 1) / config.actors;
  const int per_env =
      (per_actor + config.envs_per_actor - 1) / config.envs_per_actor;

  const Clock::time_point start = Clock::now();
  int64_t env_steps = 0;
  int64_t next_eval = config.eval_every_steps;
  for (int iteration = 0; env_steps < config.steps; ++iteration) {
    const PolicySnapshot snapshot = learner->Snapshot();
    const Clock::time_point t0 = Clock::now();
    std::vector<TrajectoryChunk> batch;
    for (auto& actor : actors) {
      RETURN_IF_ERROR(actor->SetPolicy(snapshot));
      std::vector<TrajectoryChunk> chunks = actor->Collect(per_env);
      for (auto& c : chunks) batch.push_back(std::move(c));
    }
    const double collect_s = Seconds(t0);
    // PPO-MBS: imaginary rollouts under this batch's version, once per
    // batch; without a model yet the iteration falls back to plain PPO.
    const Clock::time_point t_imagine = Clock::now();
    std::optional<std::vector<TrajectoryChunk>> imagined;
    if (model_server != nullptr) {
      ImagineRequest request{
          .policy = snapshot,
          .num_steps = config.mbs_imagined_steps,
          .horizon = config.mbs_horizon,
          .seed = Rng(config.seed).Fork(2'000'000 + iteration).Next()};
      absl::StatusOr<std::vector<TrajectoryChunk>> rollouts =
          model_server->Imagine(request);
      if (rollouts.ok()) {
        imagined = std::move(*rollouts);
      } else if (absl::IsFailedPrecondition(rollouts.status())) {
        ++fallbacks;
        if (!fallback_said && progress != nullptr) {
          std::fprintf(progress, "PPO-MBS falls back to PPO: %s\n",
                       std::string(rollouts.status().message()).c_str());
          fallback_said = true;
        }
      } else {
        return rollouts.status();
      }
    }
    const double imagine_s = Seconds(t_imagine);
    std::vector<TrajectoryChunk> real_copy;
    if (model_server != nullptr) real_copy = batch;
    const Clock::time_point t1 = Clock::now();
    ASSIGN_OR_RETURN(
        const IterationStats stats,
        learner->Update(std::move(batch), imagined ? &*imagined : nullptr));
    const double update_s = Seconds(t1);
    // Forward the real transitions; the scheduled model training runs now.
    const Clock::time_point t_model = Clock::now();
    std::string model_val_loss;
    if (model_server != nullptr) {
      for (const TrajectoryChunk& c : real_copy) {
        RETURN_IF_ERROR(model_server->AddTransitions(c));
      }
      RETURN_IF_ERROR(model_server->OnPolicyIteration(iteration));
      const ModelServerStatus status = model_server->Status();
      if (status.has_model) model_val_loss = CsvNumber(status.val_loss);
    }
    const double model_s = Seconds(t_model);
    env_steps += stats.batch_steps;
    const double wall = Seconds(start);

    RETURN_IF_ERROR(metrics->Append(
        {absl::StrCat(iteration),
         absl::StrCat(env_steps),
         CsvNumber(wall),
         stats.train_episodes > 0 ? CsvNumber(stats.train_return) : "",
         absl::StrCat(stats.train_episodes),
         Opt(stats.alpha),
         Opt(stats.ell_over_p),
         Opt(stats.js_c),
         Opt(stats.p_tilde),
         Opt(stats.alpha0),
         Opt(stats.clamped_low_frac),
         Opt(stats.clamped_high_frac),
         Opt(stats.relative_change),
         Opt(stats.distance),
         absl::StrCat(stats.imagined_steps),
         stats.fallback ? "1" : "0",
         "",
         CsvNumber(stats.approx_kl),
         CsvNumber(stats.clip_frac),
         CsvNumber(stats.ratio_dev_first),
         CsvNumber(stats.policy_loss),
         CsvNumber(stats.value_loss),
         CsvNumber(stats.entropy),
         CsvNumber(env_steps / std::max(wall, 1e-9)),
         CsvNumber(collect_s),
         CsvNumber(update_s),
         CsvNumber(imagine_s),
         CsvNumber(model_s)}));

    const bool last = env_steps >= config.steps;
    std::string eval_text;
    if (config.eval_steps > 0 && (env_steps >= next_eval || last)) {
      while (next_eval <= env_steps) next_eval += config.eval_every_steps;
      const uint64_t eval_seed =
          Rng(config.seed).Fork(1'000'000 + iteration).Next();
      ASSIGN_OR_RETURN(const EvalResult eval,
                       EvaluatePolicy(task, learner->Snapshot(),
                                      config.eval_steps, eval_seed));
      RETURN_IF_ERROR(evals->Append(
          {absl::StrCat(iteration), absl::StrCat(env_steps),
           CsvNumber(Seconds(start)), CsvNumber(eval.return_mean),
           CsvNumber(eval.return_std), absl::StrCat(eval.episodes)}));
      eval_text = absl::StrFormat(" eval %.1f", eval.return_mean);
    }
    proto::Checkpoint checkpoint;
    learner->SaveTo(&checkpoint);
    checkpoint.set_iteration(iteration);
    checkpoint.set_env_steps(env_steps);
    RETURN_IF_ERROR(
        WriteCheckpoint(dir + "/checkpoints/latest.ckpt", checkpoint));
    if (progress != nullptr) {
      std::fprintf(
          progress, "iter %d steps %lld (%.0f/s) return %s alpha %s%s%s\n",
          iteration, static_cast<long long>(env_steps),
          env_steps / std::max(wall, 1e-9),
          stats.train_episodes > 0 ? CsvNumber(stats.train_return).c_str()
                                   : "-",
          stats.alpha ? CsvNumber(*stats.alpha).c_str() : "-",
          stats.fallback ? " (MBS fallback)" : "", eval_text.c_str());
      std::fflush(progress);
    }
  }
  return absl::OkStatus();
}

}  // namespace shrinkrl
