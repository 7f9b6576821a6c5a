// The built-in tasks: docs/design.md §8 ids and order, Gym ids and any case
// accepted, unknown ids rejected with the list; every built-in task file
// loads on its model and steps.
#include <string>
#include <vector>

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
  for (const BuiltinTask& task : BuiltinTasks()) {
    ids.push_back(task.file.task.id());
  }
  EXPECT_THAT(ids,
              ElementsAre("hopper", "walker2d", "halfcheetah", "swimmer",
                          "reacher", "ant", "humanoid", "pusher",
                          "inverted_pendulum", "inverted_double_pendulum"));
}

TEST(RegistryTest, FindsTasksByOurIdGymIdAndAnyCase) {
  for (const char* id : {"hopper", "Hopper-v3", "HOPPER", "hopper-V3"}) {
    auto task = FindBuiltinTask(id);
    ASSERT_TRUE(task.ok()) << id << ": " << task.status();
    EXPECT_EQ((*task)->file.task.id(), "hopper") << id;
  }
  EXPECT_EQ((*FindBuiltinTask("HalfCheetah-v3"))->file.task.id(),
            "halfcheetah");
  EXPECT_EQ((*FindBuiltinTask("Swimmer"))->file.task.id(), "swimmer");
  EXPECT_EQ((*FindBuiltinTask("walker2d-v3"))->file.task.id(), "walker2d");
}

TEST(RegistryTest, UnknownIdIsInvalidArgumentListingKnownIds) {
  auto task = FindBuiltinTask("Hopper-v9");
  ASSERT_FALSE(task.ok());
  EXPECT_EQ(task.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(task.status().message(), HasSubstr("'Hopper-v9'"));
  EXPECT_THAT(task.status().message(), HasSubstr("inverted_double_pendulum"));
  EXPECT_THAT(task.status().message(), HasSubstr("--task FILE"));
}

TEST(RegistryTest, EveryBuiltinTaskLoadsOnItsModelAndSteps) {
  for (const BuiltinTask& builtin : BuiltinTasks()) {
    SCOPED_TRACE(builtin.file.task.id());
    auto loaded = LoadedTask::Load(builtin.file.task.id());
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    const TaskSpec& spec = (*loaded)->spec();
    EXPECT_EQ((*loaded)->model()->nu, spec.act_dim);
    EXPECT_EQ(static_cast<int>(spec.act_low.size()), spec.act_dim);
    EXPECT_EQ(static_cast<int>(spec.act_high.size()), spec.act_dim);
    EXPECT_GE(spec.frame_skip, 1);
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
