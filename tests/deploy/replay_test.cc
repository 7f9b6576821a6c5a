// `shrinkrl replay` and `shrinkrl envs`, run as the real built binary: the
// noise-0 reference trajectories of tests/data/, the output format,
// the episode end, and malformed input (exit 2 naming the line).
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/run_binary.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;

using testing::ReadTextFile;
using testing::RunResult;
using testing::RunShrinkrl;

// The reference action sequence (tests/data/README.md), one line each,
// printed with %.17g so the binary reads the exact doubles.
std::string ReferenceActions(int steps, int act_dim) {
  std::string text;
  for (int t = 0; t < steps; ++t) {
    std::vector<std::string> fields;
    for (int j = 0; j < act_dim; ++j) {
      char buffer[32];
      std::snprintf(buffer, sizeof(buffer), "%.17g",
                    0.8 * std::sin(0.3 * t * (j + 1) + j));
      fields.emplace_back(buffer);
    }
    absl::StrAppend(&text, absl::StrJoin(fields, ","), "\n");
  }
  return text;
}

std::vector<std::vector<double>> ParseCsv(const std::string& text) {
  std::vector<std::vector<double>> rows;
  for (absl::string_view line : absl::StrSplit(text, '\n', absl::SkipEmpty())) {
    std::vector<double> row;
    for (absl::string_view field : absl::StrSplit(line, ',')) {
      double value = 0;
      EXPECT_TRUE(absl::SimpleAtod(field, &value)) << field;
      row.push_back(value);
    }
    rows.push_back(row);
  }
  return rows;
}

// Compares every step before the reference's first termination (at most the
// first 15; contacts make later steps chaotic) to 1e-3.
void ExpectMatchesReference(const std::string& env, const std::string& file,
                            int act_dim) {
  const auto reference =
      ParseCsv(ReadTextFile(testing::TestDataDir() + "/" + file));
  ASSERT_EQ(reference.size(), 40u);
  const RunResult run =
      RunShrinkrl("replay --env " + env, ReferenceActions(40, act_dim));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto ours = ParseCsv(run.out);
  int compared = 0;
  for (size_t t = 0; t < std::min<size_t>(15, reference.size()); ++t) {
    ASSERT_LT(t, ours.size());
    ASSERT_EQ(ours[t].size(), reference[t].size()) << "step " << t;
    for (size_t k = 0; k < reference[t].size(); ++k) {
      EXPECT_NEAR(ours[t][k], reference[t][k], 1e-3)
          << env << " step " << t << " column " << k;
    }
    ++compared;
    if (reference[t][2] != 0) break;
  }
  EXPECT_EQ(compared, 15);
}

TEST(ReplayTest, HopperMatchesTheReferenceTrajectory) {
  ExpectMatchesReference("hopper", "hopper.csv", 3);
}

TEST(ReplayTest, HalfCheetahMatchesTheReferenceTrajectory) {
  ExpectMatchesReference("halfcheetah", "halfcheetah.csv", 6);
}

TEST(ReplayTest, StopsAfterTheTerminatingStep) {
  // The reference hopper falls at step 18: 19 lines, the last terminated.
  const RunResult run =
      RunShrinkrl("replay --env Hopper-v3", ReferenceActions(40, 3));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto rows = ParseCsv(run.out);
  ASSERT_EQ(rows.size(), 19u);
  EXPECT_EQ(rows.back()[0], 18);
  EXPECT_EQ(rows.back()[2], 1);
  for (size_t t = 0; t + 1 < rows.size(); ++t) EXPECT_EQ(rows[t][2], 0);
}

TEST(ReplayTest, StopsAtTheEpisodeLimit) {
  std::string input;
  for (int t = 0; t < 1005; ++t) input += "0,0\n";
  const RunResult run = RunShrinkrl("replay --env swimmer", input);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto rows = ParseCsv(run.out);
  ASSERT_EQ(rows.size(), 1000u);
  EXPECT_EQ(rows.back()[0], 999);
}

TEST(ReplayTest, PrintsOneFullPrecisionLinePerActionLine) {
  const RunResult run =
      RunShrinkrl("replay --env swimmer", "0.5,-0.5\n1, 0.25\r\n-1,1\n");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::vector<std::string> lines =
      absl::StrSplit(run.out, '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 3u);
  for (int t = 0; t < 3; ++t) {
    const std::vector<std::string> fields = absl::StrSplit(lines[t], ',');
    ASSERT_EQ(fields.size(), 3u + 8u) << lines[t];  // step, reward, done, obs.
    EXPECT_EQ(fields[0], std::to_string(t));
    EXPECT_EQ(fields[2], "0");
  }
  // Every number is printed with %.17g: reprinting the parsed value gives
  // back the same text, and the values are not rounded to a few digits.
  int long_fields = 0;
  for (const std::string& line : lines) {
    const std::vector<std::string> fields = absl::StrSplit(line, ',');
    for (size_t k = 1; k < fields.size(); ++k) {
      double value = 0;
      ASSERT_TRUE(absl::SimpleAtod(fields[k], &value));
      EXPECT_EQ(absl::StrFormat("%.17g", value), fields[k]);
      long_fields += fields[k].size() > 15;
    }
  }
  EXPECT_GT(long_fields, 10);
  EXPECT_TRUE(run.err.empty()) << run.err;
}

TEST(ReplayTest, ClipsActionsToTheActionRange) {
  const RunResult big = RunShrinkrl("replay --env hopper", "5,-9,1.5\n");
  const RunResult edge = RunShrinkrl("replay --env hopper", "1,-1,1\n");
  ASSERT_EQ(big.exit_code, 0) << big.err;
  EXPECT_EQ(big.out, edge.out);
}

TEST(ReplayTest, SameSeedAndNoiseGiveTheSameOutput) {
  const std::string input = ReferenceActions(10, 2);
  const RunResult a =
      RunShrinkrl("replay --env swimmer --reset-noise 1 --seed 4", input);
  const RunResult b =
      RunShrinkrl("replay --env swimmer --reset-noise 1 --seed 4", input);
  const RunResult c =
      RunShrinkrl("replay --env swimmer --reset-noise 1 --seed 5", input);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);
  EXPECT_NE(a.out, c.out);
}

TEST(ReplayTest, WrongActionWidthExits2NamingTheLine) {
  const RunResult run = RunShrinkrl("replay --env hopper", "0,0,0\n0,0\n");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("line 2"));
  EXPECT_THAT(run.err, HasSubstr("expected 3 comma-separated numbers"));
  EXPECT_THAT(run.err, HasSubstr("got 2"));
  EXPECT_EQ(ParseCsv(run.out).size(), 1u);  // The good first line stepped.
}

TEST(ReplayTest, NonNumberExits2NamingTheLineAndField) {
  const RunResult run =
      RunShrinkrl("replay --env hopper", "0,0,0\n0,0,0\n0,abc,0\n");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("line 3"));
  EXPECT_THAT(run.err, HasSubstr("field 2 ('abc')"));
}

TEST(ReplayTest, NonFiniteNumberExits2) {
  const RunResult run = RunShrinkrl("replay --env hopper", "0,nan,0\n");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("line 1"));
  EXPECT_THAT(run.err, HasSubstr("not a finite number"));
}

TEST(ReplayTest, UnknownEnvExits2ListingTheTasks) {
  const RunResult run = RunShrinkrl("replay --env Hoper", "");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("'Hoper'"));
  EXPECT_THAT(run.err, HasSubstr("halfcheetah"));
}

TEST(ReplayTest, NegativeResetNoiseExits2) {
  const RunResult run = RunShrinkrl("replay --env hopper --reset-noise -1", "");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("--reset-noise"));
}

TEST(CliTest, UnknownFlagExits2WithCli11sMessage) {
  const RunResult run = RunShrinkrl("replay --env hopper --bogus", "");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("--bogus"));
}

TEST(CliTest, HelpExits0) {
  const RunResult run = RunShrinkrl("replay --help", "");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_THAT(run.out, HasSubstr("--reset-noise"));
  EXPECT_THAT(run.out, HasSubstr("default 0"));
}

TEST(EnvsCommandTest, ListsEveryTaskWithItsDimensions) {
  const RunResult run = RunShrinkrl("envs", "");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::vector<std::string> lines =
      absl::StrSplit(run.out, '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 11u);  // Header + 10 tasks.
  EXPECT_THAT(lines[0], HasSubstr("frame_skip"));
  const std::vector<std::string> hopper =
      absl::StrSplit(lines[1], ' ', absl::SkipEmpty());
  EXPECT_THAT(hopper, ::testing::ElementsAre("hopper", "Hopper-v3", "11", "3",
                                             "18", "4", "1000"));
  // Aligned: every line has its columns at the same offsets.
  for (const std::string& line : lines) EXPECT_EQ(line.size(), lines[0].size());
}

}  // namespace
}  // namespace shrinkrl
