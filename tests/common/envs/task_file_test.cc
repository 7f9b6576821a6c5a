// Task files (proto/task.proto): a user's task loads from a file with its
// MJCF beside it, its content (not its path) makes the spec hash, and every
// kind of bad file is INVALID_ARGUMENT naming the file, the line and the
// field.
#include <fstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "common/envs/env.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/mujoco_guard.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

const auto* const kMujocoGuard = testing::InstallMujocoGuard();

// A cart on a rail with a pole, and a site at the pole's tip.
constexpr char kModel[] = R"(<mujoco model="cart">
  <worldbody>
    <body name="cart">
      <joint name="rail" type="slide" axis="1 0 0" damping="1"/>
      <geom type="box" size="0.1 0.1 0.05" mass="1"/>
      <body name="pole">
        <joint name="hinge" type="hinge" axis="0 1 0" damping="0.1"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.5" size="0.02" mass="0.1"/>
        <site name="tip" pos="0 0 0.5"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="rail" ctrllimited="true" ctrlrange="-2 2"/>
  </actuator>
</mujoco>
)";

// Line 3 is `frame_skip`, line 5 the first observation, and so on: the
// tests below change one line each.
constexpr char kTask[] = R"(id: "cart"
mjcf: "cart.xml"
frame_skip: 2
max_episode_steps: 100
observation { name: "qpos" qpos {} }
observation { name: "qvel" qvel { clip: 10 } }
extra { name: "tip" site_xpos { name: "tip" axes: "xz" } }
reward { name: "alive" constant: true }
reward { name: "ctrl" weight: -0.01 control_cost: true }
termination { healthy { source: "tip" start: 1 min: 0.3 } }
reset { qpos { scale: 0.05 } qvel { kind: normal scale: 0.05 } }
)";

class TaskFileTest : public ::testing::Test {
 protected:
  // Writes the model and `text` into a fresh folder; returns the task path.
  std::string Write(const std::string& text) {
    const std::string dir = testing::MakeTempDir("task_file_test");
    std::ofstream(dir + "/cart.xml") << kModel;
    std::ofstream(dir + "/cart.textproto") << text;
    return dir + "/cart.textproto";
  }
  // The error of loading kTask with `from` replaced by `to`.
  std::string ErrorOf(const std::string& from, const std::string& to) {
    const std::string text = absl::StrReplaceAll(kTask, {{from, to}});
    EXPECT_NE(text, kTask) << "the test's replacement matches nothing";
    auto loaded = LoadedTask::LoadTaskFile(Write(text));
    EXPECT_FALSE(loaded.ok());
    if (loaded.ok()) return "";
    EXPECT_EQ(loaded.status().code(), absl::StatusCode::kInvalidArgument);
    return std::string(loaded.status().message());
  }
};

TEST_F(TaskFileTest, LoadsATaskWithItsModelBesideIt) {
  auto loaded = LoadedTask::LoadTaskFile(Write(kTask));
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const TaskSpec& spec = (*loaded)->spec();
  EXPECT_EQ(spec.id, "cart");
  EXPECT_EQ(spec.obs_dim, 4);
  EXPECT_EQ(spec.extra_dim, 2);
  EXPECT_EQ(spec.act_dim, 1);
  EXPECT_EQ(spec.act_low, std::vector<double>{-2.0});  // The ctrlrange.
  EXPECT_EQ(spec.act_high, std::vector<double>{2.0});
  Env env(*loaded, 0, 1.0);
  std::vector<double> s(spec.model_state_dim());
  env.Reset(s);
  const StepResult r = env.Step(std::vector<double>{0.5}, s);
  ASSERT_TRUE(r.status.ok()) << r.status;
  EXPECT_DOUBLE_EQ(r.reward, 1.0 - 0.01 * 0.25);
  EXPECT_FALSE(r.terminated);
}

TEST_F(TaskFileTest, TheTipFallingBelowItsHealthyRangeTerminates) {
  auto loaded = LoadedTask::LoadTaskFile(Write(kTask));
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const Task& task = (*loaded)->task();
  std::vector<double> s(6, 0.0);
  s[5] = 0.5;  // Tip z.
  EXPECT_FALSE(task.Terminated(s));
  s[5] = 0.29;
  EXPECT_TRUE(task.Terminated(s));
  s[5] = std::nan("");
  EXPECT_TRUE(task.Terminated(s));
}

TEST_F(TaskFileTest, ReachingTheTimeLimitTerminatesWhenTheFileSaysSo) {
  auto loaded = LoadedTask::LoadTaskFile(Write(absl::StrReplaceAll(
      kTask, {{"max_episode_steps: 100",
               "max_episode_steps: 3 time_limit_terminates: true"}})));
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  Env env(*loaded, 0, 0.0);
  std::vector<double> s((*loaded)->spec().model_state_dim());
  env.Reset(s);
  StepResult r;
  for (int t = 0; t < 3; ++t) r = env.Step(std::vector<double>{0.0}, s);
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
}

TEST_F(TaskFileTest, TheSpecHashFollowsTheContentNotThePath) {
  auto a = LoadedTask::LoadTaskFile(Write(kTask));
  auto b = LoadedTask::LoadTaskFile(Write(kTask));
  auto c = LoadedTask::LoadTaskFile(
      Write(absl::StrReplaceAll(kTask, {{"-0.01", "-0.02"}})));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ((*a)->spec_hash(), (*b)->spec_hash());
  EXPECT_NE((*a)->spec_hash(), (*c)->spec_hash());
}

TEST_F(TaskFileTest, ASyntaxErrorNamesTheLineAndColumn) {
  EXPECT_THAT(ErrorOf("frame_skip: 2", "frame_skip: 2 }"),
              AllOf(HasSubstr("cart.textproto:3:15"), HasSubstr("}")));
}

TEST_F(TaskFileTest, AnUnknownFieldIsNamed) {
  EXPECT_THAT(ErrorOf("frame_skip: 2", "frame_skips: 2"),
              AllOf(HasSubstr("cart.textproto:3:"), HasSubstr("frame_skips")));
}

TEST_F(TaskFileTest, AMissingModelFileIsNamed) {
  EXPECT_THAT(ErrorOf("mjcf: \"cart.xml\"", "mjcf: \"nope.xml\""),
              AllOf(HasSubstr("cart.textproto"), HasSubstr("nope.xml")));
}

TEST_F(TaskFileTest, ASiteTheModelLacksIsNamed) {
  EXPECT_THAT(ErrorOf("name: \"tip\"", "name: \"top\""),
              AllOf(HasSubstr("cart.textproto:7:"), HasSubstr("extra[0]"),
                    HasSubstr("no site 'top'")));
}

TEST_F(TaskFileTest, AJointTheModelLacksIsNamed) {
  EXPECT_THAT(ErrorOf("qpos {}", "qpos { joint: \"elbow\" }"),
              AllOf(HasSubstr("cart.textproto:5:"), HasSubstr("observation[0]"),
                    HasSubstr("no joint 'elbow'")));
}

TEST_F(TaskFileTest, AQposIndexOutOfRangeIsNamed) {
  EXPECT_THAT(ErrorOf("qpos {}", "qpos { start: 1 end: 3 }"),
              AllOf(HasSubstr("cart.textproto:5:"),
                    HasSubstr("[1, 3) are out of range"),
                    HasSubstr("qpos has 2 entries")));
}

TEST_F(TaskFileTest, AnEmptyObservationIsRefused) {
  const std::string text = absl::StrReplaceAll(
      kTask, {{"observation { name: \"qpos\" qpos {} }\n", ""},
              {"observation { name: \"qvel\" qvel { clip: 10 } }\n", ""}});
  auto loaded = LoadedTask::LoadTaskFile(Write(text));
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(),
              AllOf(HasSubstr("cart.textproto"),
                    HasSubstr("the observation has no entries")));
}

TEST_F(TaskFileTest, AnActionRangeThatDisagreesWithTheActuatorIsRefused) {
  EXPECT_THAT(ErrorOf("frame_skip: 2", "frame_skip: 2 action_low: -1"),
              AllOf(HasSubstr("cart.textproto:3:"), HasSubstr("action_low"),
                    HasSubstr("disagrees with actuator 0's ctrlrange")));
}

TEST_F(TaskFileTest, ANegativeNoiseScaleIsRefused) {
  EXPECT_THAT(
      ErrorOf("qpos { scale: 0.05 }", "qpos { scale: -0.05 }"),
      AllOf(HasSubstr("cart.textproto:11:"), HasSubstr("reset.qpos.scale"),
            HasSubstr("expected a finite number >= 0")));
}

TEST_F(TaskFileTest, ANegativeClipIsRefused) {
  EXPECT_THAT(ErrorOf("clip: 10", "clip: -10"),
              AllOf(HasSubstr("cart.textproto:6:"), HasSubstr("clip -10")));
}

TEST_F(TaskFileTest, ATimeLimitOfZeroIsRefused) {
  EXPECT_THAT(ErrorOf("max_episode_steps: 100", "max_episode_steps: 0"),
              AllOf(HasSubstr("cart.textproto:4:"),
                    HasSubstr("max_episode_steps"), HasSubstr(">= 1")));
}

TEST_F(TaskFileTest, ARewardOfAnUnknownSourceIsNamed) {
  EXPECT_THAT(ErrorOf("control_cost: true", "distance { source: \"elbow\" }"),
              AllOf(HasSubstr("cart.textproto:9:"),
                    HasSubstr("reward[1].distance.source"),
                    HasSubstr("no source is named 'elbow'")));
}

TEST_F(TaskFileTest, APlacementThatCanNeverSucceedIsRefused) {
  EXPECT_THAT(
      ErrorOf("reset { qpos",
              "reset { placement { qpos: [0, 1] low: [0, 0] high: [0.1, 0.1] "
              "min_norm: 1 } qpos"),
      AllOf(HasSubstr("cart.textproto:11:"),
            HasSubstr("would (almost) never end")));
}

TEST_F(TaskFileTest, AMissingTaskFileIsNamed) {
  auto loaded = LoadedTask::LoadTaskFile("/nonexistent/task.textproto");
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(loaded.status().message(),
              HasSubstr("/nonexistent/task.textproto"));
}

}  // namespace
}  // namespace shrinkrl
