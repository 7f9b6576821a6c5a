// BackgroundEvaluator: results equal EvaluatePolicy's on the caller's
// thread, come back in submission order, and what is not yet taken is what
// a checkpoint keeps.
#include "learner/evaluator.h"

#include <memory>
#include <vector>

#include "gtest/gtest.h"
#include "learner/config.h"
#include "learner/learner.h"
#include "tests/support/mujoco_guard.h"

namespace shrinkrl {
namespace {

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

constexpr int64_t kEvalSteps = 400;

class EvaluatorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<std::shared_ptr<const LoadedTask>> task =
        LoadedTask::Load("hopper");
    ASSERT_TRUE(task.ok()) << task.status();
    task_ = *task;
    TrainConfig config;
    config.set_env("hopper");
    absl::StatusOr<std::unique_ptr<Learner>> learner =
        Learner::Create(config, task_);
    ASSERT_TRUE(learner.ok()) << learner.status();
    policy_ = (*learner)->Snapshot();
  }

  EvalJob Job(int64_t iteration) const {
    return {.iteration = iteration,
            .env_steps = 100 * iteration,
            .seed = static_cast<uint64_t>(7 + iteration),
            .policy = policy_};
  }

  std::shared_ptr<const LoadedTask> task_;
  PolicySnapshot policy_;
};

TEST_F(EvaluatorTest, ResultsEqualEvaluatePolicyAndComeInSubmissionOrder) {
  BackgroundEvaluator evaluator(task_, kEvalSteps, /*max_unfinished=*/2);
  for (int64_t i = 0; i < 5; ++i) evaluator.Submit(Job(i));
  double waited = -1.0;
  const std::vector<FinishedEval> finished = evaluator.Take(true, &waited);
  EXPECT_GE(waited, 0.0);
  ASSERT_EQ(finished.size(), 5u);
  for (int64_t i = 0; i < 5; ++i) {
    EXPECT_EQ(finished[i].job.iteration, i);
    ASSERT_TRUE(finished[i].result.ok()) << finished[i].result.status();
    const absl::StatusOr<EvalResult> direct =
        EvaluatePolicy(task_, policy_, kEvalSteps, Job(i).seed);
    ASSERT_TRUE(direct.ok());
    EXPECT_EQ(finished[i].result->returns, direct->returns) << "job " << i;
    EXPECT_EQ(finished[i].result->lengths, direct->lengths) << "job " << i;
  }
  EXPECT_TRUE(evaluator.Take(false).empty());
  EXPECT_TRUE(evaluator.NotTaken().empty());
}

TEST_F(EvaluatorTest, NotTakenHoldsFinishedAndUnfinishedJobsInOrder) {
  BackgroundEvaluator evaluator(task_, kEvalSteps, /*max_unfinished=*/3);
  for (int64_t i = 0; i < 3; ++i) evaluator.Submit(Job(i));
  // Whatever has finished by now, nothing was taken: all three are kept.
  std::vector<EvalJob> kept = evaluator.NotTaken();
  ASSERT_EQ(kept.size(), 3u);
  for (int64_t i = 0; i < 3; ++i) {
    EXPECT_EQ(kept[i].iteration, i);
    EXPECT_EQ(kept[i].seed, Job(i).seed);
    EXPECT_EQ(kept[i].policy.params, policy_.params);
  }
  ASSERT_EQ(evaluator.Take(true).size(), 3u);
  EXPECT_TRUE(evaluator.NotTaken().empty());
}

TEST_F(EvaluatorTest, AnEvaluatorWithQueuedJobsStopsWhenDestroyed) {
  auto evaluator =
      std::make_unique<BackgroundEvaluator>(task_, 20 * kEvalSteps, 4);
  for (int64_t i = 0; i < 4; ++i) evaluator->Submit(Job(i));
  evaluator.reset();  // Returns after at most the running job.
  SUCCEED();
}

}  // namespace
}  // namespace shrinkrl
