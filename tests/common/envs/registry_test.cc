// The task registry: docs/design.md §8 ids and order, Gym ids and any case
// accepted, unknown ids rejected with the list; every task's spec is
// consistent with its model file.
#include <string>
#include <vector>

#include "common/envs/assets.h"
#include "common/envs/env.h"
#include "common/envs/tasks.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"

namespace shrinkrl {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

TEST(RegistryTest, ListsTheTenTasksInDesignOrder) {
  std::vector<std::string> ids;
  for (const Task* task : AllTasks()) ids.push_back(task->spec().id);
  EXPECT_THAT(ids,
              ElementsAre("hopper", "walker2d", "halfcheetah", "swimmer",
                          "reacher", "ant", "humanoid", "pusher",
                          "inverted_pendulum", "inverted_double_pendulum"));
}

TEST(RegistryTest, FindsTasksByOurIdGymIdAndAnyCase) {
  for (const char* id : {"hopper", "Hopper-v3", "HOPPER", "hopper-V3"}) {
    auto task = FindTask(id);
    ASSERT_TRUE(task.ok()) << id << ": " << task.status();
    EXPECT_EQ((*task)->spec().id, "hopper") << id;
  }
  EXPECT_EQ((*FindTask("HalfCheetah-v3"))->spec().id, "halfcheetah");
  EXPECT_EQ((*FindTask("Swimmer"))->spec().id, "swimmer");
  EXPECT_EQ((*FindTask("walker2d-v3"))->spec().id, "walker2d");
}

TEST(RegistryTest, UnknownIdIsInvalidArgumentListingKnownIds) {
  auto task = FindTask("Hopper-v9");
  ASSERT_FALSE(task.ok());
  EXPECT_EQ(task.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(task.status().message(), HasSubstr("'Hopper-v9'"));
  EXPECT_THAT(task.status().message(), HasSubstr("inverted_double_pendulum"));
}

TEST(RegistryTest, EveryTaskSpecMatchesItsModel) {
  for (const Task* task : AllTasks()) {
    const TaskSpec& spec = task->spec();
    SCOPED_TRACE(spec.id);
    ASSERT_TRUE(FindAsset(spec.model_file).ok());
    auto loaded = LoadedTask::Load(spec.id);
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    EXPECT_EQ((*loaded)->model()->nu, spec.act_dim);
    EXPECT_EQ(static_cast<int>(spec.act_low.size()), spec.act_dim);
    EXPECT_EQ(static_cast<int>(spec.act_high.size()), spec.act_dim);
    for (int i = 0; i < spec.act_dim; ++i) {
      EXPECT_LT(spec.act_low[i], spec.act_high[i]);
    }
    EXPECT_GE(spec.frame_skip, 1);
    EXPECT_GE(spec.extra_dim, 0);
    for (int index : spec.translation_indices) {
      EXPECT_GE(index, 0);
      EXPECT_LT(index, spec.model_state_dim());
    }
    // Every task resets and steps on its model without a MuJoCo message.
    Env env(*loaded, 1, 1.0);
    std::vector<double> s(spec.model_state_dim());
    env.Reset(s);
    EXPECT_TRUE(
        env.Step(std::vector<double>(spec.act_dim, 0.0), s).status.ok());
  }
}

}  // namespace
}  // namespace shrinkrl
