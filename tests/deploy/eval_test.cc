// `shrinkrl eval` end to end through the real binary on a run trained by the
// test itself: episode count, determinism for a seed, run directory versus
// checkpoint file, and the one-line errors for bad paths and files.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "common/checkpoint.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/run_binary.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;
using testing::ReadTextFile;
using testing::RunShrinkrl;
using ::testing::StartsWith;

class EvalTest : public ::testing::Test {
 protected:
  // One tiny training run shared by every test (about a second).
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::MakeTempDir("eval"));
    const testing::RunResult run = RunShrinkrl(
        "train --in-process --env inverted_pendulum --steps 2000 "
        "--batch-steps 500 --inner-iters 2 --eval-steps 0 --seed 3 --name r",
        "", *dir_);
    ASSERT_EQ(run.exit_code, 0) << run.err;
  }
  static void TearDownTestSuite() { delete dir_; }

  static std::string RunDir() { return *dir_ + "/runs/r"; }

  // The newest checkpoint file of the run (what `eval RUN_DIR` uses).
  static std::string NewestCheckpoint() {
    std::string newest;
    for (const auto& entry :
         std::filesystem::directory_iterator(RunDir() + "/checkpoints")) {
      const std::string path = entry.path().string();
      if (absl::EndsWith(path, ".ckpt") && path > newest) newest = path;
    }
    return newest;
  }

  static std::vector<std::string> Lines(const std::string& text) {
    return absl::StrSplit(text, '\n', absl::SkipEmpty());
  }

  // stdout without its first line (which names the checkpoint file).
  static std::string WithoutHeader(const std::string& text) {
    const size_t newline = text.find('\n');
    return newline == std::string::npos ? "" : text.substr(newline + 1);
  }

  static std::string* dir_;
};

std::string* EvalTest::dir_ = nullptr;

TEST_F(EvalTest, PrintsSummaryAndOneLinePerRequestedEpisode) {
  const testing::RunResult run =
      RunShrinkrl("eval '" + RunDir() + "' --episodes 4 --seed 1");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::vector<std::string> lines = Lines(run.out);
  ASSERT_EQ(lines.size(), 6u) << run.out;  // Header, summary, 4 episodes.
  EXPECT_THAT(lines[0], HasSubstr("env inverted_pendulum"));
  EXPECT_THAT(lines[1], StartsWith("episodes 4 return_mean "));
  double sum = 0.0;
  for (int i = 0; i < 4; ++i) {
    const std::vector<std::string> f = absl::StrSplit(lines[2 + i], ' ');
    ASSERT_EQ(f.size(), 6u) << lines[2 + i];
    EXPECT_EQ(f[0], "episode");
    EXPECT_EQ(f[1], std::to_string(i));
    double value = 0.0;
    ASSERT_TRUE(absl::SimpleAtod(f[3], &value)) << lines[2 + i];
    sum += value;
  }
  const std::vector<std::string> summary = absl::StrSplit(lines[1], ' ');
  double mean = 0.0;
  ASSERT_TRUE(absl::SimpleAtod(summary[3], &mean)) << lines[1];
  EXPECT_NEAR(mean, sum / 4, 1e-5);
}

TEST_F(EvalTest, DefaultIsTenEpisodes) {
  const testing::RunResult run = RunShrinkrl("eval '" + RunDir() + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(Lines(run.out).size(), 12u) << run.out;
  EXPECT_THAT(run.out, HasSubstr("\nepisodes 10 "));
}

TEST_F(EvalTest, SameSeedGivesIdenticalOutputAndOtherSeedsDiffer) {
  const std::string args = "eval '" + RunDir() + "' --episodes 5 --seed ";
  const testing::RunResult a = RunShrinkrl(args + "7");
  const testing::RunResult b = RunShrinkrl(args + "7");
  const testing::RunResult c = RunShrinkrl(args + "8");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);
  EXPECT_NE(a.out, c.out);
}

TEST_F(EvalTest, StepsLimitCutsEveryEpisode) {
  const testing::RunResult run = RunShrinkrl(
      "eval '" + RunDir() + "' --episodes 3 --steps-limit 4 --seed 2");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::vector<std::string> lines = Lines(run.out);
  ASSERT_EQ(lines.size(), 5u) << run.out;
  for (int i = 2; i < 5; ++i) {
    const std::vector<std::string> f = absl::StrSplit(lines[i], ' ');
    int length = 0;
    ASSERT_TRUE(absl::SimpleAtoi(f.back(), &length)) << lines[i];
    EXPECT_GE(length, 1);
    EXPECT_LE(length, 4);
  }
}

TEST_F(EvalTest, RunDirectoryUsesItsNewestCheckpoint) {
  const std::string file = NewestCheckpoint();
  ASSERT_FALSE(file.empty());
  const testing::RunResult from_dir =
      RunShrinkrl("eval '" + RunDir() + "' --episodes 2 --seed 4");
  const testing::RunResult from_file =
      RunShrinkrl("eval '" + file + "' --episodes 2 --seed 4");
  ASSERT_EQ(from_dir.exit_code, 0) << from_dir.err;
  ASSERT_EQ(from_file.exit_code, 0) << from_file.err;
  EXPECT_THAT(from_dir.out, HasSubstr("env_steps 2000"));
  EXPECT_EQ(WithoutHeader(from_dir.out), WithoutHeader(from_file.out));
}

TEST_F(EvalTest, MissingPathExitsTwoNamingIt) {
  const std::string path = *dir_ + "/no-such-run";
  const testing::RunResult run = RunShrinkrl("eval '" + path + "'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr(path));
  EXPECT_EQ(Lines(run.err).size(), 1u) << run.err;
  EXPECT_EQ(run.out, "");
}

TEST_F(EvalTest, DirectoryWithoutCheckpointsExitsTwoNamingIt) {
  const std::string path = testing::MakeTempDir("not_a_run");
  const testing::RunResult run = RunShrinkrl("eval '" + path + "'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr(path));
  EXPECT_THAT(run.err, HasSubstr("without checkpoints"));
}

TEST_F(EvalTest, CorruptedCheckpointExitsTwoNamingTheFile) {
  std::string bytes = ReadTextFile(NewestCheckpoint());
  ASSERT_GT(bytes.size(), 1000u);
  for (size_t i = bytes.size() / 2; i < bytes.size() / 2 + 16; ++i) {
    bytes[i] = static_cast<char>(bytes[i] ^ 0x5a);
  }
  const std::string path = testing::MakeTempDir("corrupt") + "/bad.ckpt";
  std::ofstream(path, std::ios::binary) << bytes;
  const testing::RunResult run = RunShrinkrl("eval '" + path + "'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr(path));
  EXPECT_EQ(Lines(run.err).size(), 1u) << run.err;
}

TEST_F(EvalTest, CheckpointOfUnknownTaskExitsTwoNamingTheTask) {
  absl::StatusOr<proto::Checkpoint> checkpoint =
      ReadCheckpoint(NewestCheckpoint());
  ASSERT_TRUE(checkpoint.ok()) << checkpoint.status();
  checkpoint->mutable_learner()->set_env("no_such_task");
  const std::string path = testing::MakeTempDir("unknown") + "/x.ckpt";
  ASSERT_TRUE(WriteCheckpoint(path, *checkpoint).ok());
  const testing::RunResult run = RunShrinkrl("eval '" + path + "'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("no_such_task"));
  EXPECT_EQ(Lines(run.err).size(), 1u) << run.err;
}

// Issue 10, defect 3: a policy with a NaN or a value beyond the float range
// is refused (it used to evaluate to return 0 with exit 0).
TEST_F(EvalTest, NonFinitePolicyExitsTwoNamingTheFile) {
  for (const double bad : {std::nan(""), 1e39}) {
    absl::StatusOr<proto::Checkpoint> checkpoint =
        ReadCheckpoint(NewestCheckpoint());
    ASSERT_TRUE(checkpoint.ok()) << checkpoint.status();
    bool changed = false;
    for (proto::Tensor& t : *checkpoint->mutable_tensors()) {
      if (t.name() == "policy") {
        t.set_values(7, bad);
        changed = true;
      }
    }
    ASSERT_TRUE(changed);
    const std::string path = testing::MakeTempDir("nonfinite") + "/x.ckpt";
    ASSERT_TRUE(WriteCheckpoint(path, *checkpoint).ok());
    const testing::RunResult run = RunShrinkrl("eval '" + path + "'");
    EXPECT_EQ(run.exit_code, 2) << bad;
    EXPECT_THAT(run.err, HasSubstr("non-finite parameter"));
    EXPECT_THAT(run.err, HasSubstr("at index 7"));
    EXPECT_THAT(run.err, HasSubstr(path));
    EXPECT_EQ(run.out, "");
  }
}

}  // namespace
}  // namespace shrinkrl
