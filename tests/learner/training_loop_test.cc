// The training loop (learner/training_loop.h) against a model server that
// is busy: RESOURCE_EXHAUSTED from Imagine (too many calls in progress on
// the server, issue 10 item 4) falls back to PPO for the iteration, counted
// and logged, instead of ending the run.
#include "learner/training_loop.h"

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "actor/actor_core.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "model_server/model_server.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/run_binary.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

// One actor collecting the whole batch in this process.
class OneActor final : public BatchSource {
 public:
  OneActor(std::shared_ptr<const LoadedTask> task, int batch_steps)
      : core_(std::move(task), ActorOptions{.actor_id = 0, .seed = 3}),
        batch_steps_(batch_steps) {}
  absl::StatusOr<CollectedBatch> Collect(
      const PolicySnapshot& snapshot) override {
    if (absl::Status s = core_.SetPolicy(snapshot); !s.ok()) return s;
    CollectedBatch batch;
    batch.chunks = core_.Collect(batch_steps_);
    return batch;
  }
  void SaveTo(proto::Checkpoint*) const override {}
  absl::Status LoadFrom(const proto::Checkpoint&) override {
    return absl::OkStatus();
  }

 private:
  ActorCore core_;
  const int batch_steps_;
};

// A model server core whose Imagine is always refused as busy.
class BusyModel final : public ModelClient {
 public:
  explicit BusyModel(std::unique_ptr<ModelServer> core)
      : core_(std::move(core)) {}
  absl::StatusOr<std::vector<TrajectoryChunk>> Imagine(
      const ImagineRequest&) override {
    ++refused;
    return absl::ResourceExhaustedError("Imagine: 4 calls are in progress");
  }
  absl::Status AddIteration(int64_t iteration,
                            const std::vector<TrajectoryChunk>& c) override {
    for (const TrajectoryChunk& chunk : c) {
      if (absl::Status s = core_->AddTransitions(chunk); !s.ok()) return s;
    }
    return core_->OnPolicyIteration(iteration);
  }
  absl::StatusOr<ModelServerStatus> Status() override {
    return core_->Status();
  }
  absl::Status Save(int64_t, proto::Checkpoint*) override {
    return absl::OkStatus();
  }
  absl::Status Restore(const proto::Checkpoint&) override {
    return absl::OkStatus();
  }
  int refused = 0;

 private:
  std::unique_ptr<ModelServer> core_;
};

TEST(TrainingLoopTest, BusyModelServerFallsBackToPpoForTheIteration) {
  absl::StatusOr<std::shared_ptr<const LoadedTask>> task =
      LoadedTask::Load("hopper");
  ASSERT_TRUE(task.ok()) << task.status();
  TrainConfig config;
  config.set_env("hopper");
  config.set_algo(TrainConfig::ppo_mbs);
  config.set_batch_steps(300);
  config.set_steps(900);
  config.set_inner_iters(2);
  config.set_subbatches(4);
  config.set_eval_steps(0);
  config.set_mbs_imagined_steps(300);
  config.set_out(testing::MakeTempDir("busy_model"));
  config.set_name("busy");
  ModelServerOptions options;
  options.sync_model = true;
  options.model.hidden = {16, 16};
  options.epochs = 1;
  absl::StatusOr<std::unique_ptr<ModelServer>> core =
      ModelServer::Create(*task, options);
  ASSERT_TRUE(core.ok()) << core.status();
  BusyModel model(*std::move(core));
  OneActor actors(*task, config.batch_steps());
  const absl::Status status =
      RunTraining(config, *task, actors, &model, nullptr);
  ASSERT_TRUE(status.ok()) << status;
  EXPECT_GT(model.refused, 0);
  const testing::CsvRows rows =
      testing::ReadCsv(config.out() + "/busy/metrics.csv");
  ASSERT_EQ(rows.size(), 3u);
  for (const auto& row : rows) {
    EXPECT_EQ(row.at("fallback"), "1") << "iteration " << row.at("iteration");
    EXPECT_EQ(row.at("imag_steps"), "0");
  }
}

}  // namespace
}  // namespace shrinkrl
