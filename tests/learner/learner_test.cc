#include "learner/learner.h"

#include <cmath>

#include "actor/actor_core.h"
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
  c.env = env;
  c.batch_steps = 400;
  c.inner_iters = 3;
  c.subbatches = 4;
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

}  // namespace
}  // namespace shrinkrl
