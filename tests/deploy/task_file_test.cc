// `--task FILE` end to end, with the real built binary: the example task of
// deploy/examples/ learns, a bad task file is exit 2 naming the line, an
// --env that names another task is refused, a
// distributed run carries the file to its actors, and --resume refuses a
// task file whose content changed.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
#include "common/random.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/run_binary.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using testing::ReadCsv;
using testing::ReadTextFile;
using testing::RunResult;
using testing::RunShrinkrl;

const std::string kExampleDir =
    std::string(SHRINKRL_TEST_DATA_DIR) + "/../../deploy/examples/point_reach";
const std::string kExample = kExampleDir + "/point_reach.textproto";

// A copy of the example task's folder, so that a test may change it.
std::string CopyExample(const std::string& dir) {
  std::filesystem::copy(kExampleDir, dir + "/task");
  return dir + "/task/point_reach.textproto";
}

// The return of one episode of uniform random actions in [-1, 1]^2, by
// `shrinkrl replay` with the task's own reset distribution.
double RandomPolicyReturn(uint64_t seed) {
  Rng rng(seed);
  std::string actions;
  for (int t = 0; t < 200; ++t) {
    absl::StrAppendFormat(&actions, "%.17g,%.17g\n", rng.Uniform(-1, 1),
                          rng.Uniform(-1, 1));
  }
  const RunResult r =
      RunShrinkrl(absl::StrCat("replay --task ", kExample,
                               " --reset-noise 1 --seed ", seed),
                  actions);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  double sum = 0.0;
  int steps = 0;
  for (absl::string_view line :
       absl::StrSplit(r.out, '\n', absl::SkipEmpty())) {
    const std::vector<absl::string_view> fields = absl::StrSplit(line, ',');
    double reward = 0.0;
    EXPECT_TRUE(absl::SimpleAtod(fields[1], &reward)) << line;
    sum += reward;
    ++steps;
  }
  EXPECT_EQ(steps, 200);
  return sum;
}

TEST(TaskFileTest, TheExampleTaskLearnsWellAboveARandomPolicy) {
  double random = 0.0;
  for (uint64_t seed = 1; seed <= 5; ++seed) random += RandomPolicyReturn(seed);
  random /= 5;
  const std::string out = testing::MakeTempDir("task_file_test");
  const RunResult r = RunShrinkrl(absl::StrCat(
      "train --in-process --task ", kExample,
      " --steps 200000 --batch-steps 1000 --eval-every-steps 100000 "
      "--eval-steps 4000 --seed 0 --out ",
      out, " --name reach"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = ReadCsv(out + "/reach/eval.csv");
  ASSERT_EQ(rows.size(), 2u);
  double trained = 0.0;
  ASSERT_TRUE(absl::SimpleAtod(rows.back().at("eval_return_mean"), &trained));
  // Measured: random about -140, trained about -40.
  EXPECT_GT(trained, random + 40.0) << "random " << random;
  const std::string config = ReadTextFile(out + "/reach/config.json");
  EXPECT_THAT(config, AllOf(HasSubstr("\"env\": \"point_reach\""),
                            HasSubstr("point_reach.textproto"),
                            HasSubstr("\"task_hash\"")));
}

TEST(TaskFileTest, ABadTaskFileIsExitTwoNamingTheFileAndLine) {
  const std::string dir = testing::MakeTempDir("task_file_test");
  const std::string task = CopyExample(dir);
  std::string text = ReadTextFile(task);
  text = absl::StrReplaceAll(
      text, {{"minus_body: \"mass\"", "minus_body: \"puck\""}});
  std::ofstream(task) << text;
  const RunResult r = RunShrinkrl(absl::StrCat(
      "train --in-process --task ", task, " --steps 1000 --out ", dir));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err,
              AllOf(HasSubstr("point_reach.textproto:"),
                    HasSubstr("observation[2]"), HasSubstr("no body 'puck'")));
}

TEST(TaskFileTest, AnEnvThatIsNotTheTaskFilesIsAUsageError) {
  RunResult r =
      RunShrinkrl(absl::StrCat("train --env hopper --task ", kExample));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("name different tasks"));
  r = RunShrinkrl(absl::StrCat("replay --env hopper --task ", kExample));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("name different tasks"));
  // The file's own id is accepted beside it (as deploy/compose.yaml passes).
  r = RunShrinkrl(absl::StrCat("replay --env point_reach --task ", kExample));
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST(TaskFileTest, ADistributedRunGivesItsActorsTheTaskFile) {
  const std::string out = testing::MakeTempDir("task_file_test");
  const RunResult r = RunShrinkrl(absl::StrCat(
      "train --task ", kExample,
      " --actors 2 --steps 4000 --batch-steps 1000 --eval-every-steps 4000 "
      "--eval-steps 400 --seed 0 --out ",
      out, " --name dist"));
  ASSERT_EQ(r.exit_code, 0)
      << r.err << ReadTextFile(out + "/dist/logs/actor-0.log");
  EXPECT_EQ(ReadCsv(out + "/dist/metrics.csv").size(), 4u);
}

TEST(TaskFileTest, ResumeRefusesATaskFileWhoseContentChanged) {
  const std::string dir = testing::MakeTempDir("task_file_test");
  const std::string task = CopyExample(dir);
  const std::string flags = absl::StrCat(
      "train --in-process --task ", task,
      " --batch-steps 1000 --eval-every-steps 2000 --eval-steps 400 --seed 0 "
      "--out ",
      dir, " --name run");
  ASSERT_EQ(RunShrinkrl(flags + " --steps 2000").exit_code, 0);
  // The same content resumes.
  RunResult r = RunShrinkrl(flags + " --steps 3000 --resume");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string text = ReadTextFile(task);
  std::ofstream(task) << absl::StrReplaceAll(text, {{"-0.05", "-0.5"}});
  r = RunShrinkrl(flags + " --steps 4000 --resume");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, AllOf(HasSubstr("the task is not the run's"),
                           HasSubstr("point_reach.textproto")));
  EXPECT_EQ(ReadCsv(dir + "/run/metrics.csv").size(), 3u);
}

}  // namespace
}  // namespace shrinkrl
