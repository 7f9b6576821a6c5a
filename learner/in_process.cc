#include "learner/in_process.h"

#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "actor/actor_core.h"
#include "common/checkpoint.h"
#include "common/fork_join_pool.h"
#include "common/status_macros.h"
#include "learner/run_dir.h"
#include "learner/training_loop.h"
#include "model_server/model_server.h"
#include "model_server/model_state_files.h"

namespace shrinkrl {
namespace {

// The actors as components: each collects its quota of ⌈B / N⌉ steps per
// version (docs/design.md §4 flow control), the actors side by side on
// --learner-threads threads; the batch holds their chunks in actor order,
// whichever thread stepped them.
class LocalActors final : public BatchSource {
 public:
  LocalActors(const TrainConfig& config, std::shared_ptr<const LoadedTask> task)
      : config_(config), pool_(ResolveThreads(config.learner_threads())) {
    for (int a = 0; a < config.actors(); ++a) {
      actors_.push_back(std::make_unique<ActorCore>(
          task, ActorOptions{.actor_id = a,
                             .num_envs = config.envs_per_actor(),
                             .seed = config.seed(),
                             .reset_noise_scale = config.reset_noise(),
                             .chunk_length = config.chunk_length()}));
    }
  }

  absl::StatusOr<CollectedBatch> Collect(
      const PolicySnapshot& snapshot) override {
    const int per_actor =
        (config_.batch_steps() + config_.actors() - 1) / config_.actors();
    const int per_env =
        (per_actor + config_.envs_per_actor() - 1) / config_.envs_per_actor();
    std::vector<absl::StatusOr<std::vector<TrajectoryChunk>>> parts(
        actors_.size());
    pool_.Run(static_cast<int>(actors_.size()), [&](int a, int) {
      const absl::Status set = actors_[a]->SetPolicy(snapshot);
      parts[a] = set.ok() ? actors_[a]->Collect(per_env)
                          : absl::StatusOr<std::vector<TrajectoryChunk>>(set);
    });
    CollectedBatch batch;
    for (absl::StatusOr<std::vector<TrajectoryChunk>>& part : parts) {
      RETURN_IF_ERROR(part.status());
      for (TrajectoryChunk& c : *part) batch.chunks.push_back(std::move(c));
    }
    return batch;
  }

  void SaveTo(proto::Checkpoint* c) const override {
    for (size_t a = 0; a < actors_.size(); ++a) {
      actors_[a]->SaveTo(absl::StrCat("actor", a), c);
    }
  }

  absl::Status LoadFrom(const proto::Checkpoint& c) override {
    for (size_t a = 0; a < actors_.size(); ++a) {
      RETURN_IF_ERROR(actors_[a]->LoadFrom(absl::StrCat("actor", a), c));
    }
    return absl::OkStatus();
  }

 private:
  const TrainConfig config_;
  ForkJoinPool pool_;
  std::vector<std::unique_ptr<ActorCore>> actors_;
};

// The model server as a component in sync mode (deterministic), its state
// in checkpoints/model-<iteration>.ckpt beside the main file.
class LocalModel final : public ModelClient {
 public:
  LocalModel(std::unique_ptr<ModelServer> server, const std::string& dir,
             int64_t keep_every)
      : server_(std::move(server)), files_(dir + "/checkpoints", keep_every) {}

  absl::StatusOr<std::vector<TrajectoryChunk>> Imagine(
      const ImagineRequest& request) override {
    return server_->Imagine(request);
  }

  absl::Status AddIteration(
      int64_t iteration, const std::vector<TrajectoryChunk>& chunks) override {
    for (const TrajectoryChunk& c : chunks) {
      RETURN_IF_ERROR(server_->AddTransitions(c));
    }
    return server_->OnPolicyIteration(iteration);
  }

  absl::StatusOr<ModelServerStatus> Status() override {
    return server_->Status();
  }

  absl::Status Save(int64_t iteration, proto::Checkpoint*) override {
    proto::Checkpoint m;
    server_->ToCheckpoint(&m, files_.BufferFrom());
    return files_.Write(iteration, std::move(m));
  }

  absl::Status Restore(const proto::Checkpoint& main) override {
    ASSIGN_OR_RETURN(const proto::Checkpoint m,
                     ModelStateFiles::Read(files_.PathOf(main.iteration())));
    RETURN_IF_ERROR(server_->FromCheckpoint(m));
    files_.Restored(m);
    return absl::OkStatus();
  }

  std::vector<std::string> CheckpointKinds() const override {
    return {"model", "buffer"};
  }

 private:
  std::unique_ptr<ModelServer> server_;
  ModelStateFiles files_;  // checkpoints/model-*.ckpt and their segments.
};

}  // namespace

std::unique_ptr<BatchSource> MakeLocalActors(
    const TrainConfig& config, std::shared_ptr<const LoadedTask> task) {
  return std::make_unique<LocalActors>(config, std::move(task));
}

ModelServerOptions InProcessModelServerOptions(const TrainConfig& config) {
  ModelServerOptions options;
  options.sync_model = true;
  options.seed = ModelServerSeed(config.seed());
  options.ensemble = {.members = config.dynamics_ensemble(),
                      .elites = config.dynamics_elites()};
  options.model.gaussian = config.dynamics_head() == TrainConfig::gaussian;
  return options;
}

absl::Status RunInProcess(const TrainConfig& config, std::FILE* progress,
                          const EvalRecorderFactory& make_recorder) {
  RETURN_IF_ERROR(ValidateConfig(config));
  if (config.mbs_strict()) {
    // In one process the first model exists only after iteration 0's
    // training, so waiting for it would wait forever.
    return absl::InvalidArgumentError(
        "--mbs-strict needs the distributed runtime (a model server to wait "
        "for); --in-process runs fall back to PPO until the first model");
  }
  ASSIGN_OR_RETURN(std::shared_ptr<const LoadedTask> task,
                   LoadedTask::LoadEnvOrFile(config.env(), config.task_file()));
  std::unique_ptr<BatchSource> actors = MakeLocalActors(config, task);
  std::unique_ptr<LocalModel> model;
  if (config.algo() == TrainConfig::ppo_mbs) {
    ASSIGN_OR_RETURN(
        std::unique_ptr<ModelServer> server,
        ModelServer::Create(task, InProcessModelServerOptions(config)));
    model =
        std::make_unique<LocalModel>(std::move(server), RunDirectory(config),
                                     config.keep_checkpoint_every());
  }
  return RunTraining(config, task, *actors, model.get(), progress, nullptr,
                     make_recorder ? make_recorder(task, config) : nullptr);
}

}  // namespace shrinkrl
