// `shrinkrl plot` end to end: the real binary running deploy/plot_run.py
// under /usr/bin/python3 on runs trained by the test itself. Tests that
// draw are skipped (with the reason) where Debian's python3-matplotlib is
// not installed.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/run_binary.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;
using testing::ReadTextFile;
using testing::RunShrinkrl;

// Whether `path` holds a PNG image (its 8-byte signature).
bool IsPng(const std::string& path) {
  return ReadTextFile(path).starts_with("\x89PNG\r\n\x1a\n");
}

bool Exists(const std::string& path) { return std::filesystem::exists(path); }

// The flags of the tiny runs the tests plot, by run name.
std::string TrainFlags(const std::string& name) {
  if (name == "mbs") {  // Shrinkage and model columns; about 2 s.
    return "--env hopper --algo ppo-mbs --steps 1500 --batch-steps 500 "
           "--inner-iters 2 --eval-every-steps 500 --eval-steps 200";
  }
  // Plain PPO: neither alpha nor a model.
  return "--env inverted_pendulum --algo ppo --steps 1000 --batch-steps 500 "
         "--inner-iters 2 --eval-every-steps 500 --eval-steps 200";
}

class PlotTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::MakeTempDir("plot"));
  }
  static void TearDownTestSuite() { delete dir_; }

  // Tests that draw need matplotlib; the error paths exit before importing
  // it and run everywhere.
  static bool SkipWithoutMatplotlib() {
    static const bool has = std::system(
                                "/usr/bin/python3 -c 'import matplotlib' "
                                ">/dev/null 2>&1") == 0;
    return !has;
  }

  // The run directory called `name`, trained on first use (each CTest case
  // is its own process, so only the runs a test needs are trained).
  static std::string Run(const std::string& name) {
    const std::string path = *dir_ + "/runs/" + name;
    if (!Exists(path)) {
      const testing::RunResult run = RunShrinkrl(
          "train --in-process " + TrainFlags(name) + " --seed 1 --name " + name,
          "", *dir_);
      EXPECT_EQ(run.exit_code, 0) << run.err;
    }
    return path;
  }

  static std::string* dir_;
};

std::string* PlotTest::dir_ = nullptr;

#define SKIP_WITHOUT_MATPLOTLIB()                                  \
  if (SkipWithoutMatplotlib()) {                                   \
    GTEST_SKIP() << "/usr/bin/python3 has no matplotlib (apt-get " \
                    "install python3-matplotlib)";                 \
  }

TEST_F(PlotTest, MbsRunGetsAllThreePngsInItsDirectory) {
  // The tiny run must have logged what the last two plots draw.
  SKIP_WITHOUT_MATPLOTLIB();
  const std::string metrics = ReadTextFile(Run("mbs") + "/metrics.csv");
  ASSERT_THAT(metrics, HasSubstr("model_val_loss"));
  const testing::RunResult run = RunShrinkrl("plot '" + Run("mbs") + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  for (const char* png : {"learning_curve.png", "shrinkage.png", "model.png"}) {
    EXPECT_TRUE(IsPng(Run("mbs") + "/" + png)) << png << "\n" << run.out;
    EXPECT_THAT(run.out, HasSubstr(png));
  }
}

TEST_F(PlotTest, PlainPpoRunGetsOnlyTheLearningCurveAndSaysWhy) {
  SKIP_WITHOUT_MATPLOTLIB();
  const std::string out = testing::MakeTempDir("plot_ppo");
  const testing::RunResult run =
      RunShrinkrl("plot '" + Run("ppo") + "' --out '" + out + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(IsPng(out + "/learning_curve.png"));
  EXPECT_FALSE(Exists(out + "/shrinkage.png"));
  EXPECT_FALSE(Exists(out + "/model.png"));
  EXPECT_THAT(run.out, HasSubstr("no shrinkage.png"));
  EXPECT_THAT(run.out, HasSubstr("no model.png"));
}

TEST_F(PlotTest, SeveralRunsAreOverlaidIntoTheOutFolder) {
  SKIP_WITHOUT_MATPLOTLIB();
  const std::string out = testing::MakeTempDir("plot_both") + "/pngs";
  const testing::RunResult run = RunShrinkrl(
      "plot '" + Run("ppo") + "' '" + Run("mbs") + "' --out '" + out + "'");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  // The runs without alpha / model loss are left out of those plots, the
  // MBS run still draws them.
  for (const char* png : {"learning_curve.png", "shrinkage.png", "model.png"}) {
    EXPECT_TRUE(IsPng(out + "/" + png)) << png;
  }
  EXPECT_FALSE(Exists(Run("ppo") + "/model.png"));
}

TEST_F(PlotTest, NonRunDirectoryExitsTwoNamingTheMissingFile) {
  const std::string empty = testing::MakeTempDir("plot_empty");
  const testing::RunResult run = RunShrinkrl("plot '" + empty + "'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr(empty + "/metrics.csv"));
  EXPECT_THAT(run.err, HasSubstr("not a run directory"));
  EXPECT_FALSE(Exists(empty + "/learning_curve.png"));
}

TEST_F(PlotTest, MissingColumnExitsTwoNamingTheColumn) {
  const std::string dir = testing::MakeTempDir("plot_column");
  std::ofstream(dir + "/eval.csv")
      << "iteration,env_steps,wall_s,eval_return_mean,eval_return_std,"
         "episodes\n";
  std::ofstream(dir + "/metrics.csv") << "iteration,env_steps\n0,500\n";
  const testing::RunResult run = RunShrinkrl("plot '" + dir + "'");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("train_return"));
  EXPECT_THAT(run.err, HasSubstr(dir + "/metrics.csv"));
}

}  // namespace
}  // namespace shrinkrl
