#include "learner/learner.h"

#include <climits>
#include <cmath>
#include <vector>

#include "actor/actor_core.h"
#include "google/protobuf/util/message_differencer.h"
#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

std::shared_ptr<const LoadedTask> Load(const char* id) {
  absl::StatusOr<std::shared_ptr<const LoadedTask>> task = LoadedTask::Load(id);
  EXPECT_TRUE(task.ok()) << task.status();
  return *task;
}

TrainConfig SmallConfig(const char* env) {
  TrainConfig c;
  c.set_env(env);
  c.set_batch_steps(400);
  c.set_inner_iters(3);
  c.set_subbatches(4);
  return c;
}

std::vector<TrajectoryChunk> Collect(ActorCore& actor, const Learner& learner,
                                     int steps) {
  EXPECT_TRUE(actor.SetPolicy(learner.Snapshot()).ok());
  return actor.Collect(steps);
}

// At inner iteration 0 the learner evaluates log pi with exactly the
// parameters and normalizer the actor used, so every ratio is 1 and
// nothing is clipped — also after the normalizer has moved.
// Found by tests/fuzz/policy_update (regression input there): hidden sizes
// from the wire used to size the actor's policy before they were checked
// against the parameters, so a hidden layer of 119 500 541 overflowed an
// int (and could ask for gigabytes). Such snapshots are refused, and the
// actor keeps the policy it had.
TEST(LearnerTest, ActorRefusesASnapshotWhoseSizesDoNotFitItsParameters) {
  auto task = Load("hopper");
  auto learner = *Learner::Create(SmallConfig("hopper"), task);
  ActorCore actor(task, {.seed = 3});
  PolicySnapshot good = learner->Snapshot();
  good.version = 4;
  ASSERT_TRUE(actor.SetPolicy(good).ok());
  for (const std::vector<int>& hidden :
       {std::vector<int>{119'500'541}, std::vector<int>{INT_MAX, INT_MAX},
        std::vector<int>{64, 0}, std::vector<int>{}}) {
    PolicySnapshot bad = good;
    bad.version = 5;
    bad.hidden = hidden;
    EXPECT_EQ(actor.SetPolicy(bad).code(), absl::StatusCode::kInvalidArgument)
        << hidden.size();
  }
  EXPECT_EQ(actor.policy_version(), 4);
  EXPECT_FALSE(actor.Collect(2).empty());
}

TEST(LearnerTest, RatiosAreOneAtInnerIterationZero) {
  auto task = Load("hopper");
  TrainConfig config = SmallConfig("hopper");
  auto learner = *Learner::Create(config, task);
  ActorCore actor(task, {.num_envs = 2, .seed = 3});
  for (int iteration = 0; iteration < 3; ++iteration) {
    absl::StatusOr<IterationStats> stats =
        learner->Update(Collect(actor, *learner, 200), nullptr);
    ASSERT_TRUE(stats.ok()) << stats.status();
    EXPECT_LT(stats->ratio_dev_first, 1e-5) << "iteration " << iteration;
    EXPECT_EQ(stats->clip_frac_first, 0.0);
  }
}

// The gradient study's probe computes what inner step 0 of Update would
// (same loss and KL) and leaves the learner as it was.
TEST(LearnerTest, ProbeFirstInnerStepIsUpdatesFirstStepAndChangesNothing) {
  auto task = Load("hopper");
  auto learner = *Learner::Create(SmallConfig("hopper"), task);
  ActorCore actor(task, {.num_envs = 2, .seed = 5});
  ASSERT_TRUE(learner->Update(Collect(actor, *learner, 200), nullptr).ok());
  const std::vector<TrajectoryChunk> batch = Collect(actor, *learner, 200);
  absl::StatusOr<GradientProbe> first =
      learner->ProbeFirstInnerStep(batch, nullptr);
  ASSERT_TRUE(first.ok()) << first.status();
  absl::StatusOr<GradientProbe> again =
      learner->ProbeFirstInnerStep(batch, nullptr);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(first->stats.gradient, again->stats.gradient);
  EXPECT_EQ(first->stats.variance.size(), first->stats.gradient.size());
  EXPECT_FALSE(first->target);  // PPO has none.
  absl::StatusOr<IterationStats> stats = learner->Update(batch, nullptr);
  ASSERT_TRUE(stats.ok());
  EXPECT_DOUBLE_EQ(stats->inner[0].policy_loss, first->stats.loss);
  EXPECT_DOUBLE_EQ(stats->inner[0].approx_kl, first->stats.approx_kl);
}

// For PPO-STS the probe's target is the smoother's, as inner step 0 uses.
TEST(LearnerTest, ProbeFirstInnerStepOfStsHasTheSmoothersTarget) {
  auto task = Load("hopper");
  TrainConfig config = SmallConfig("hopper");
  config.set_algo(TrainConfig::ppo_sts);
  auto learner = *Learner::Create(config, task);
  ActorCore actor(task, {.num_envs = 2, .seed = 6});
  ASSERT_TRUE(learner->Update(Collect(actor, *learner, 200), nullptr).ok());
  absl::StatusOr<GradientProbe> probe =
      learner->ProbeFirstInnerStep(Collect(actor, *learner, 200), nullptr);
  ASSERT_TRUE(probe.ok()) << probe.status();
  ASSERT_TRUE(probe->target);
  EXPECT_EQ(*probe->target, learner->sts_history().Target());
}

// Issue 10, defect 3: an update that would make the policy non-finite (here
// a NaN action, which ValidateChunk refuses on the wire) is undone: the next
// version keeps every parameter, the iteration says so, and the learner goes
// on to update normally.
TEST(LearnerTest, NonFiniteUpdateIsUndoneAndCounted) {
  auto task = Load("hopper");
  auto learner = *Learner::Create(SmallConfig("hopper"), task);
  ActorCore actor(task, {.num_envs = 2, .seed = 3});
  std::vector<TrajectoryChunk> batch = Collect(actor, *learner, 200);
  batch[0].actions[0] = std::nan("");
  const PolicySnapshot before = learner->Snapshot();
  absl::StatusOr<IterationStats> stats = learner->Update(batch, nullptr);
  ASSERT_TRUE(stats.ok()) << stats.status();
  EXPECT_TRUE(stats->skipped);
  const PolicySnapshot after = learner->Snapshot();
  EXPECT_EQ(after.version, before.version + 1);
  EXPECT_EQ(after.params, before.params);
  proto::Checkpoint checkpoint;
  learner->SaveTo(&checkpoint);
  for (const proto::Tensor& t : checkpoint.tensors()) {
    for (double v : t.values()) ASSERT_TRUE(std::isfinite(v)) << t.name();
  }
  stats = learner->Update(Collect(actor, *learner, 200), nullptr);
  ASSERT_TRUE(stats.ok()) << stats.status();
  EXPECT_FALSE(stats->skipped);
  EXPECT_NE(learner->Snapshot().params, before.params);
}

// A learner checkpoint holds the learner's own state as a LearnerState
// message (no blobs), and a learner restored from it goes on exactly as
// the one that wrote it: the same next update.
TEST(LearnerTest, CheckpointHoldsTypedStateAndResumesTheSameUpdate) {
  auto task = Load("hopper");
  TrainConfig config = SmallConfig("hopper");
  config.set_algo(TrainConfig::ppo_sts);
  auto learner = *Learner::Create(config, task);
  ActorCore actor(task, {.num_envs = 2, .seed = 6});
  ASSERT_TRUE(learner->Update(Collect(actor, *learner, 200), nullptr).ok());
  proto::Checkpoint checkpoint;
  learner->SaveTo(&checkpoint);
  EXPECT_TRUE(checkpoint.blobs().empty());
  ASSERT_TRUE(checkpoint.has_learner());
  EXPECT_EQ(checkpoint.learner().env(), "hopper");
  EXPECT_EQ(checkpoint.learner().version(), 1);
  EXPECT_EQ(checkpoint.learner().sts_history().count(), 1);
  EXPECT_EQ(checkpoint.learner().reward_streams_size(), 2) << "2 envs";

  auto restored = *Learner::Create(config, task);
  ASSERT_TRUE(restored->LoadFrom(checkpoint).ok());
  const std::vector<TrajectoryChunk> batch = Collect(actor, *learner, 200);
  absl::StatusOr<IterationStats> a = learner->Update(batch, nullptr);
  absl::StatusOr<IterationStats> b = restored->Update(batch, nullptr);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->policy_loss, b->policy_loss);
  EXPECT_EQ(learner->Snapshot().params, restored->Snapshot().params);
  EXPECT_EQ(learner->Snapshot().version, restored->Snapshot().version);
}

// The update's tasks (the value loss, each sub-batch's gradient) are
// reduced in one order whatever ran them: --learner-threads does not
// change a bit of what an update computes, PPO-STS's statistics included.
TEST(LearnerTest, UpdatesOnOneAndOnThreeThreadsAreIdentical) {
  auto task = Load("hopper");
  TrainConfig config = SmallConfig("hopper");
  config.set_algo(TrainConfig::ppo_sts);
  config.set_subbatches(8);
  config.set_learner_threads(1);
  auto one = *Learner::Create(config, task);
  config.set_learner_threads(3);
  auto three = *Learner::Create(config, task);
  ActorCore actor(task, {.num_envs = 2, .seed = 8});
  for (int i = 0; i < 2; ++i) {
    const std::vector<TrajectoryChunk> batch = Collect(actor, *one, 200);
    absl::StatusOr<IterationStats> a = one->Update(batch, nullptr);
    absl::StatusOr<IterationStats> b = three->Update(batch, nullptr);
    ASSERT_TRUE(a.ok() && b.ok());
    ASSERT_EQ(a->inner.size(), b->inner.size());
    for (size_t k = 0; k < a->inner.size(); ++k) {
      EXPECT_EQ(a->inner[k].policy_loss, b->inner[k].policy_loss);
      EXPECT_EQ(a->inner[k].value_loss, b->inner[k].value_loss);
      ASSERT_EQ(a->inner[k].shrink.has_value(), b->inner[k].shrink.has_value());
      if (a->inner[k].shrink) {
        EXPECT_EQ(a->inner[k].shrink->alpha, b->inner[k].shrink->alpha);
      }
    }
    EXPECT_EQ(one->Snapshot().params, three->Snapshot().params)
        << "update " << i;
  }
  proto::Checkpoint a, b;
  one->SaveTo(&a);
  three->SaveTo(&b);
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(a, b));
}

// learner/shrink_target.h: the targets each algorithm's inner steps shrink
// towards, and what each feeds back into the STS history.
TEST(ShrinkTargetTest, PpoHasNoTarget) {
  GaussianPolicy<float> policy(3, 2);
  EXPECT_FALSE(MakeNoTarget()->ForStep(policy).has_value());
}

TEST(ShrinkTargetTest, StsInnerHistoryTakesEveryStepsGradient) {
  GaussianPolicy<float> policy(3, 2);
  GradientSmoother history(2), expected(2);
  auto target = MakeStsTarget(&history, TrainConfig::inner, 0.5);
  EXPECT_FALSE(target->ForStep(policy).has_value());  // No history yet.
  const Eigen::VectorXd g1{{1.0, 2.0}}, g2{{3.0, -1.0}};
  target->AfterStep(g1);
  expected.Add(g1, 0.5);
  EXPECT_EQ(*target->ForStep(policy), expected.Target());
  target->AfterStep(g2);
  target->AfterUpdate(2);
  expected.Add(g2, 0.5);
  EXPECT_EQ(history.Target(), expected.Target());
  EXPECT_EQ(history.count(), 2);
}

TEST(ShrinkTargetTest, StsBatchHistoryTakesTheUpdatesMeanGradient) {
  GaussianPolicy<float> policy(3, 2);
  GradientSmoother history(2);
  history.Add(Eigen::VectorXd{{10.0, 10.0}}, 1.0);
  auto target = MakeStsTarget(&history, TrainConfig::batch, 0.5);
  const Eigen::VectorXd before = history.Target();
  target->AfterStep(Eigen::VectorXd{{1.0, 2.0}});
  target->AfterStep(Eigen::VectorXd{{3.0, -4.0}});
  EXPECT_EQ(*target->ForStep(policy), before);  // Unchanged within it.
  target->AfterUpdate(2);
  // Old entry weight 0.5^2, the mean (2, -1) weight 1.
  const Eigen::VectorXd want =
      (0.25 * Eigen::VectorXd{{10.0, 10.0}} + Eigen::VectorXd{{2.0, -1.0}}) /
      1.25;
  EXPECT_NEAR((history.Target() - want).norm(), 0.0, 1e-12);
}

// Above 2 * kMbsMinRowsPerThread rows the two halves run on two threads:
// the same mean gradient, summed in another order.
TEST(ShrinkTargetTest, MbsTargetOfALargeBatchIsItsGradientInTwoHalves) {
  Rng rng(6);
  GaussianPolicy<float> policy(3, 2);
  policy.Init(rng);
  const int n = 2 * kMbsMinRowsPerThread + 1;
  PpoBatch<float> batch;
  batch.obs = RowMatrix<float>::Random(n, 3);
  batch.actions = RowMatrix<float>::Random(n, 2);
  batch.old_log_prob = Vector<float>::Constant(n, -1.5f);
  batch.advantages = Vector<float>::Random(n);
  const PpoOptions options{.clip_epsilon = 0.2};
  const Eigen::VectorXd whole =
      PpoPolicyGradient<float>(policy, batch, options, 1, nullptr).gradient;
  const Eigen::VectorXd halves =
      *MakeMbsTarget(batch, options)->ForStep(policy);
  EXPECT_NE(whole, halves);  // Rounded differently: it really took halves.
  EXPECT_LT((halves - whole).norm(), 1e-5 * whole.norm());
}

TEST(ShrinkTargetTest, MbsTargetIsTheImaginaryBatchsGradientAtEachStep) {
  Rng rng(5);
  GaussianPolicy<float> policy(3, 2);
  policy.Init(rng);
  PpoBatch<float> batch;
  batch.obs = RowMatrix<float>::Random(40, 3);
  batch.actions = RowMatrix<float>::Random(40, 2);
  batch.old_log_prob = Vector<float>::Constant(40, -1.5f);
  batch.advantages = Vector<float>::Random(40);
  const PpoOptions options{.clip_epsilon = 0.2};
  auto target = MakeMbsTarget(batch, options);
  for (int step = 0; step < 2; ++step) {
    EXPECT_EQ(
        *target->ForStep(policy),
        PpoPolicyGradient<float>(policy, batch, options, 1, nullptr).gradient);
    Eigen::VectorXf params = policy.FlatParams();
    params.array() += 0.01f;  // The next step's parameters.
    policy.SetFlatParams(params);
  }
}

}  // namespace
}  // namespace shrinkrl
