// `shrinkrl gradient-study` end to end through the real binary on a tiny
// PPO-STS Hopper run trained by the test itself: the CSV has one row per
// (checkpoint, estimator, units), MSE = squared bias + variance in every
// row, and bad input exits 2 with a message naming it; a tiny PPO-MBS run
// gets the MBS target's rows.
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>
#include <string>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/run_binary.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;
using testing::RunShrinkrl;

class GradientStudyTest : public ::testing::Test {
 protected:
  // Three checkpoints (iterations 0-2) of 400-step batches.
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::MakeTempDir("gradient_study"));
    const testing::RunResult run = RunShrinkrl(
        "train --in-process --env hopper --algo ppo-sts --steps 1200 "
        "--batch-steps 400 --inner-iters 2 --subbatches 4 --eval-steps 0 "
        "--seed 3 --name r",
        "", *dir_);
    ASSERT_EQ(run.exit_code, 0) << run.err;
  }
  static void TearDownTestSuite() { delete dir_; }

  static std::string RunDir() { return *dir_ + "/runs/r"; }

  static double Number(const std::map<std::string, std::string>& row,
                       const std::string& column) {
    double v = NAN;
    EXPECT_TRUE(absl::SimpleAtod(row.at(column), &v))
        << column << " '" << row.at(column) << "'";
    return v;
  }

  static std::string* dir_;
};

std::string* GradientStudyTest::dir_ = nullptr;

TEST_F(GradientStudyTest, WritesEveryEstimatorInBothUnitsAtEveryCheckpoint) {
  const std::string out = *dir_ + "/study.csv";
  const testing::RunResult run = RunShrinkrl(
      "gradient-study --run '" + RunDir() +
      "' --truth-batches 4 --replicates 3 --seed 2 --out '" + out + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const testing::CsvRows rows = testing::ReadCsv(out);
  std::set<std::pair<std::string, std::string>> seen;
  std::set<std::string> iterations;
  for (const auto& row : rows) {
    seen.insert({row.at("estimator"), row.at("units")});
    iterations.insert(row.at("iteration"));
    const double mse = Number(row, "mse");
    EXPECT_NEAR(mse, Number(row, "sq_bias") + Number(row, "variance"),
                1e-8 * std::abs(mse))
        << row.at("estimator") << " " << row.at("units");
    EXPECT_GE(Number(row, "variance_se"), 0.0);
    const bool js = row.at("estimator") == "js_sts";
    EXPECT_EQ(row.at("alpha_mean").empty(),
              !js && row.at("estimator").rfind("alpha", 0) != 0);
  }
  EXPECT_EQ(iterations, (std::set<std::string>{"0", "1", "2"}));
  for (const char* estimator : {"g_c", "sts", "js_sts", "alpha0.25_sts",
                                "alpha0.5_sts", "alpha0.75_sts"}) {
    for (const char* units : {"euclid", "whitened"}) {
      EXPECT_TRUE(seen.count({estimator, units})) << estimator << " " << units;
    }
  }
  EXPECT_EQ(rows.size(), 3u * 6u * 2u);
}

TEST_F(GradientStudyTest, StudiesOnlyTheNamedCheckpoints) {
  const std::string out = *dir_ + "/one.csv";
  const testing::RunResult run = RunShrinkrl(
      "gradient-study --run '" + RunDir() +
      "' --checkpoints 1 --truth-batches 3 --replicates 3 --out '" + out + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  for (const auto& row : testing::ReadCsv(out)) {
    EXPECT_EQ(row.at("iteration"), "1");
  }
}

// Without --out the CSV goes into the run directory, where `shrinkrl plot`
// finds it and draws the Figures 1-2 panels.
TEST_F(GradientStudyTest, PlotDrawsTheStudyOfTheRunDirectory) {
  if (std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") !=
      0) {
    GTEST_SKIP() << "/usr/bin/python3 has no matplotlib";
  }
  const testing::RunResult study =
      RunShrinkrl("gradient-study --run '" + RunDir() +
                  "' --checkpoints 0,2 --truth-batches 3 --replicates 3");
  ASSERT_EQ(study.exit_code, 0) << study.err;
  EXPECT_THAT(study.out, HasSubstr(RunDir() + "/gradient-study.csv"));
  const std::string out = *dir_ + "/pngs";
  const testing::RunResult plot =
      RunShrinkrl("plot '" + RunDir() + "' --out '" + out + "'");
  ASSERT_EQ(plot.exit_code, 0) << plot.err;
  EXPECT_TRUE(testing::ReadTextFile(out + "/gradient_study.png")
                  .starts_with("\x89PNG\r\n\x1a\n"));
}

// A PPO-MBS run's checkpoints hold the model server's state: the study
// imagines the MBS target from each replicate's states with that frozen
// model and writes the same estimator rows for it.
// A PPO-MBS run of two 400-step iterations in DIR/runs/m.
void TrainTinyMbsRun(const std::string& dir) {
  const testing::RunResult train = RunShrinkrl(
      "train --in-process --env hopper --algo ppo-mbs --steps 800 "
      "--batch-steps 400 --inner-iters 2 --subbatches 4 --eval-steps 0 "
      "--mbs-imagined-steps 400 --seed 4 --name m",
      "", dir);
  ASSERT_EQ(train.exit_code, 0) << train.err;
}

TEST_F(GradientStudyTest, MbsRunGetsTheMbsTargetRows) {
  const std::string dir = testing::MakeTempDir("gradient_study_mbs");
  ASSERT_NO_FATAL_FAILURE(TrainTinyMbsRun(dir));
  const std::string out = dir + "/mbs.csv";
  const testing::RunResult run = RunShrinkrl(
      "gradient-study --run '" + dir +
      "/runs/m' --checkpoints 1 --truth-batches 3 --replicates 3 --out '" +
      out + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::set<std::string> estimators;
  for (const auto& row : testing::ReadCsv(out)) {
    estimators.insert(row.at("estimator"));
    const double mse = Number(row, "mse");
    EXPECT_NEAR(mse, Number(row, "sq_bias") + Number(row, "variance"),
                1e-8 * std::abs(mse));
  }
  EXPECT_EQ(estimators,
            (std::set<std::string>{"g_c", "mbs", "js_mbs", "alpha0.25_mbs",
                                   "alpha0.5_mbs", "alpha0.75_mbs"}));
}

// --retrain-dynamics: the MBS target of a fresh ensemble trained on the
// checkpoint's buffer, against the same truth and batches: the g_c rows are
// the frozen model's study's, the MBS rows are not.
TEST_F(GradientStudyTest, RetrainedEnsembleChangesOnlyTheMbsRows) {
  const std::string dir = testing::MakeTempDir("gradient_study_retrain");
  ASSERT_NO_FATAL_FAILURE(TrainTinyMbsRun(dir));
  std::map<std::string, std::map<std::string, std::string>> rows[2];
  const char* retrain[2] = {"",
                            " --retrain-dynamics 3 --retrain-elites 2 "
                            "--retrain-head gaussian"};
  for (int i = 0; i < 2; ++i) {
    const std::string out = absl::StrCat(dir, "/study", i, ".csv");
    const testing::RunResult run = RunShrinkrl(
        "gradient-study --run '" + dir +
        "/runs/m' --checkpoints 1 --truth-batches 3 --replicates 3 --out '" +
        out + "'" + retrain[i]);
    ASSERT_EQ(run.exit_code, 0) << run.err;
    for (const auto& row : testing::ReadCsv(out)) {
      rows[i][row.at("estimator") + "/" + row.at("units")] = row;
    }
  }
  ASSERT_EQ(rows[0].size(), rows[1].size());
  EXPECT_EQ(rows[0].at("g_c/whitened"), rows[1].at("g_c/whitened"));
  EXPECT_NE(rows[0].at("mbs/whitened").at("mse"),
            rows[1].at("mbs/whitened").at("mse"));
}

TEST_F(GradientStudyTest, MoreElitesThanMembersExitTwoNamingTheFlag) {
  const testing::RunResult run =
      RunShrinkrl("gradient-study --run '" + RunDir() +
                  "' --retrain-dynamics 2 --retrain-elites 3");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("--retrain-elites 3"));
}

TEST_F(GradientStudyTest, MissingRunDirectoryExitsTwoNamingIt) {
  const testing::RunResult run =
      RunShrinkrl("gradient-study --run /nonexistent/run-dir");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("/nonexistent/run-dir"));
}

TEST_F(GradientStudyTest, AbsentCheckpointExitsTwoNamingIt) {
  const testing::RunResult run =
      RunShrinkrl("gradient-study --run '" + RunDir() + "' --checkpoints 7");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("iteration 7"));
}

TEST_F(GradientStudyTest, TooFewReplicatesExitTwoNamingTheFlag) {
  const testing::RunResult run =
      RunShrinkrl("gradient-study --run '" + RunDir() + "' --replicates 2");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("--replicates"));
}

TEST_F(GradientStudyTest, UnknownFlagExitsTwoNamingIt) {
  const testing::RunResult run =
      RunShrinkrl("gradient-study --run '" + RunDir() + "' --bogus 1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("--bogus"));
}

}  // namespace
}  // namespace shrinkrl
