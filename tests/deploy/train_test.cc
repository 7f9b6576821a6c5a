// `shrinkrl train --in-process` end to end through the real binary: the run
// directory, determinism for a seed, learning on InvertedPendulum, and the
// errors a user sees for bad flags.
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/run_binary.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;
using testing::ReadTextFile;
using testing::RunShrinkrl;
using testing::WithoutWallClock;

constexpr char kSmallRun[] =
    "train --in-process --env hopper --algo ppo-sts --steps 1200 "
    "--batch-steps 400 --inner-iters 3 --eval-every-steps 800 --eval-steps 300 "
    "--seed 5 --name r";

TEST(TrainTest, InProcessRunWritesTheRunDirectory) {
  const std::string dir = testing::MakeTempDir("train");
  const testing::RunResult run = RunShrinkrl(kSmallRun, "", dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string metrics = ReadTextFile(dir + "/runs/r/metrics.csv");
  const std::vector<std::string> rows =
      absl::StrSplit(metrics, '\n', absl::SkipEmpty());
  EXPECT_EQ(rows.size(), 4u);  // Header + 3 iterations.
  EXPECT_THAT(rows[0], HasSubstr("iteration,env_steps,wall_s,train_return"));
  EXPECT_THAT(ReadTextFile(dir + "/runs/r/config.json"),
              HasSubstr("\"algo\": \"ppo-sts\""));
  const std::vector<std::string> evals = absl::StrSplit(
      ReadTextFile(dir + "/runs/r/eval.csv"), '\n', absl::SkipEmpty());
  EXPECT_EQ(evals.size(), 3u);  // Header + evaluations at 800 and 1200 steps.
}

TEST(TrainTest, SameSeedGivesIdenticalMetricsApartFromWallClock) {
  const std::string a = testing::MakeTempDir("train_a");
  const std::string b = testing::MakeTempDir("train_b");
  ASSERT_EQ(RunShrinkrl(kSmallRun, "", a).exit_code, 0);
  ASSERT_EQ(RunShrinkrl(kSmallRun, "", b).exit_code, 0);
  const std::string ma =
      WithoutWallClock(ReadTextFile(a + "/runs/r/metrics.csv"));
  EXPECT_FALSE(ma.empty());
  EXPECT_EQ(ma, WithoutWallClock(ReadTextFile(b + "/runs/r/metrics.csv")));
}

TEST(TrainTest, ExistingRunDirectoryIsRefusedWithoutResume) {
  const std::string dir = testing::MakeTempDir("train");
  ASSERT_EQ(RunShrinkrl(kSmallRun, "", dir).exit_code, 0);
  const std::string before = ReadTextFile(dir + "/runs/r/metrics.csv");
  const testing::RunResult again = RunShrinkrl(kSmallRun, "", dir);
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_THAT(again.err, HasSubstr("already exists"));
  EXPECT_EQ(ReadTextFile(dir + "/runs/r/metrics.csv"), before);
}

TEST(TrainTest, BadFlagValuesGetOneLineErrorsNamingTheFlag) {
  for (const auto& [args, flag] :
       std::vector<std::pair<std::string, std::string>>{
           {"--batch-steps 1", "--batch-steps"},
           {"--sts-rho 1.5", "--sts-rho"},
           {"--env nope", "unknown task 'nope'"},
           {"--algo sgd", "--algo"},
           {"--js-c nope", "whitened"},
           {"--policy-lr -1", "--policy-lr"}}) {
    const testing::RunResult run = RunShrinkrl("train --in-process " + args);
    EXPECT_EQ(run.exit_code, 2) << args;
    EXPECT_THAT(run.err, HasSubstr(flag)) << args;
  }
}

// Learning sanity (issue 4): PPO with the paper preset solves
// InvertedPendulum (evaluation return >= 900) within 100 000 steps; here
// this takes about 10 s.
TEST(TrainTest, PpoSolvesInvertedPendulum) {
  const std::string dir = testing::MakeTempDir("train_ip");
  const testing::RunResult run = RunShrinkrl(
      "train --in-process --env inverted_pendulum --algo ppo --steps 100000 "
      "--eval-every-steps 20000 --eval-steps 5000 --seed 0 --name ip",
      "", dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::vector<std::string> rows = absl::StrSplit(
      ReadTextFile(dir + "/runs/ip/eval.csv"), '\n', absl::SkipEmpty());
  ASSERT_GE(rows.size(), 2u);
  const std::vector<std::string> last = absl::StrSplit(rows.back(), ',');
  double eval_return = 0;
  ASSERT_TRUE(absl::SimpleAtod(last[3], &eval_return)) << rows.back();
  EXPECT_GE(eval_return, 900.0);
}

}  // namespace
}  // namespace shrinkrl
