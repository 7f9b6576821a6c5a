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
using ::testing::Not;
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
              HasSubstr("\"algo\": \"ppo_sts\""));
  const std::vector<std::string> evals = absl::StrSplit(
      ReadTextFile(dir + "/runs/r/eval.csv"), '\n', absl::SkipEmpty());
  EXPECT_EQ(evals.size(), 3u);  // Header + evaluations at 800 and 1200 steps.
}

// Iterations 1 and 2 evaluate (at 800 and 1 200 steps), beside training:
// eval_s is what the loop waited for the evaluator, 0 where it submitted
// none, and the last iteration waits for every evaluation. Every iteration
// checkpoints, and each row holds the checkpoint of the row before.
TEST(TrainTest, MetricsTimeTheEvaluationAndThePreviousCheckpoint) {
  const std::string dir = testing::MakeTempDir("train");
  ASSERT_EQ(RunShrinkrl(kSmallRun, "", dir).exit_code, 0);
  const testing::CsvRows rows = testing::ReadCsv(dir + "/runs/r/metrics.csv");
  ASSERT_EQ(rows.size(), 3u);
  const auto seconds = [&](int row, const char* column) {
    double s = -1.0;
    EXPECT_TRUE(absl::SimpleAtod(rows[row].at(column), &s))
        << column << " of row " << row << ": " << rows[row].at(column);
    return s;
  };
  EXPECT_EQ(seconds(0, "eval_s"), 0.0);
  EXPECT_GE(seconds(1, "eval_s"), 0.0);
  EXPECT_GT(seconds(2, "eval_s"), 0.0);
  EXPECT_EQ(rows[0].at("prev_checkpoint_s"), "");
  EXPECT_GT(seconds(1, "prev_checkpoint_s"), 0.0);
  EXPECT_GT(seconds(2, "prev_checkpoint_s"), 0.0);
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
           {"--js-c calibrated --subbatches 5", "--subbatches"},
           {"--policy-lr -1", "--policy-lr"}}) {
    const testing::RunResult run = RunShrinkrl("train --in-process " + args);
    EXPECT_EQ(run.exit_code, 2) << args;
    EXPECT_THAT(run.err, HasSubstr(flag)) << args;
  }
}

constexpr char kSmallMbs[] =
    "train --in-process --env hopper --algo ppo-mbs --steps 1200 "
    "--batch-steps 400 --inner-iters 2 --subbatches 4 --eval-steps 0 "
    "--mbs-horizon 10 --seed 5 --name m";

// The paper's order (the default, --mbs-start-states current): iteration 0
// forwards its batch, the model trains on it (iteration 0 is on the
// schedule; one process trains in step) and the rollouts start from that
// batch, so nothing falls back. With `buffer`, iteration 0 imagines before
// any model exists and falls back, by design, without a warning.
TEST(TrainTest, MbsImaginesAfterForwardingTheBatchByDefault) {
  const std::string current = testing::MakeTempDir("train_mbs");
  const testing::RunResult a = RunShrinkrl(kSmallMbs, "", current);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const testing::CsvRows rows =
      testing::ReadCsv(current + "/runs/m/metrics.csv");
  ASSERT_EQ(rows.size(), 3u);
  for (const auto& row : rows) {
    EXPECT_EQ(row.at("fallback"), "0");
    EXPECT_NE(row.at("imag_steps"), "0");
  }
  EXPECT_THAT(ReadTextFile(current + "/runs/m/config.json"),
              HasSubstr("\"mbs_start_states\": \"current\""));

  const std::string buffer = testing::MakeTempDir("train_mbs_buffer");
  const testing::RunResult b = RunShrinkrl(
      std::string(kSmallMbs) + " --mbs-start-states buffer", "", buffer);
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const testing::CsvRows old = testing::ReadCsv(buffer + "/runs/m/metrics.csv");
  ASSERT_EQ(old.size(), 3u);
  EXPECT_EQ(old[0].at("fallback"), "1");
  EXPECT_EQ(old[1].at("fallback"), "0");
  EXPECT_THAT(b.out, HasSubstr("(MBS warm-up)"));
  EXPECT_THAT(b.out, Not(HasSubstr("warning")));
}

// --fixed-alpha measures no James-Stein statistics: those columns stay empty
// (they used to read alpha0 = 1, ell_over_p = js_c = 0) and no alpha0
// warning is printed.
TEST(TrainTest, FixedAlphaLeavesTheUnmeasuredColumnsEmpty) {
  const std::string dir = testing::MakeTempDir("train_fixed");
  const testing::RunResult run =
      RunShrinkrl(std::string(kSmallRun) + " --fixed-alpha 0.5", "", dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const testing::CsvRows rows = testing::ReadCsv(dir + "/runs/r/metrics.csv");
  ASSERT_EQ(rows.size(), 3u);
  // Iteration 0 has no STS history; then alpha is the fixed one.
  EXPECT_EQ(rows[0].at("alpha"), "");
  for (size_t i = 1; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].at("alpha"), "0.5");
    for (const char* column :
         {"alpha0", "ell_over_p", "ell_null_over_p", "js_c", "p_tilde"}) {
      EXPECT_EQ(rows[i].at(column), "") << column;
    }
    EXPECT_NE(rows[i].at("rel_change"), "");
  }
  EXPECT_THAT(run.out, Not(HasSubstr("warning")));
}

// --js-c calibrated end to end: config.json names it, and every iteration
// that shrank logs the cross-fitted null ℓ̂_null/p beside ℓ/p, with js_c =
// (ℓ̂_null/p)·(p − 2) (both are means over the same inner steps, and c is
// linear in the null), p = 5 126 policy parameters on Hopper. The per-step
// null is in inner.csv too.
TEST(TrainTest, CalibratedConstantIsTheLoggedNullTimesPMinusTwo) {
  const std::string dir = testing::MakeTempDir("train_calibrated");
  const testing::RunResult run =
      RunShrinkrl(std::string(kSmallRun) + " --js-c calibrated", "", dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(ReadTextFile(dir + "/runs/r/config.json"),
              HasSubstr("\"js_c\": \"calibrated\""));
  const testing::CsvRows rows = testing::ReadCsv(dir + "/runs/r/metrics.csv");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].at("ell_null_over_p"), "");  // No STS history yet.
  for (size_t i = 1; i < rows.size(); ++i) {
    double null_ratio = 0.0, c = 0.0;
    ASSERT_TRUE(absl::SimpleAtod(rows[i].at("ell_null_over_p"), &null_ratio));
    ASSERT_TRUE(absl::SimpleAtod(rows[i].at("js_c"), &c));
    EXPECT_GT(null_ratio, 0.0);
    EXPECT_NEAR(c / null_ratio, 5124.0, 1e-4);
  }
  const testing::CsvRows inner = testing::ReadCsv(dir + "/runs/r/inner.csv");
  ASSERT_FALSE(inner.empty());
  EXPECT_NE(inner.back().at("ell_null_over_p"), "");
}

// The cleanrl preset carries CleanRL's recipe into the resolved config
// (issue 14, item 4), and a short run with it trains.
TEST(TrainTest, CleanrlPresetResolvesCleanrlsChoices) {
  const std::string dir = testing::MakeTempDir("train_cleanrl");
  const testing::RunResult run = RunShrinkrl(
      "train --in-process --env hopper --algo ppo --preset cleanrl "
      "--steps 4096 --eval-steps 0 --seed 1 --name c",
      "", dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string config = ReadTextFile(dir + "/runs/c/config.json");
  for (const char* line :
       {"\"batch_steps\": 2048", "\"minibatches\": 32",
        "\"max_grad_norm\": 0.5", "\"reward_clip\": 10",
        "\"bootstrap_truncation\": false", "\"minibatch_adv_norm\": true",
        "\"joint_grad_clip\": true", "\"value_loss_coef\": 0.5"}) {
    EXPECT_THAT(config, HasSubstr(line));
  }
  EXPECT_EQ(testing::ReadCsv(dir + "/runs/c/metrics.csv").size(), 2u);
}

// --truncation overrides either preset: on Reacher every episode ends at
// its 50-step limit, so bootstrapping those cuts or treating them as
// terminal changes the value targets, and with them the first update's
// value loss; config.json records the choice.
TEST(TrainTest, TruncationFlagDecidesWhetherTimeLimitCutsBootstrap) {
  const std::string dir = testing::MakeTempDir("train_truncation");
  const auto run = [&](const std::string& flags, const std::string& name) {
    const testing::RunResult r = RunShrinkrl(
        "train --in-process --env reacher --algo ppo --eval-steps 0 --seed 3 "
        "--name " +
            name + " " + flags,
        "", dir);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const testing::CsvRows rows =
        testing::ReadCsv(dir + "/runs/" + name + "/metrics.csv");
    EXPECT_EQ(rows.size(), 1u);
    return rows.empty() ? std::string() : rows[0].at("value_loss");
  };
  const std::string paper = run("--steps 500", "paper");
  const std::string terminate =
      run("--steps 500 --truncation terminate", "terminate");
  const std::string cleanrl = run("--steps 2048 --preset cleanrl", "c");
  const std::string bootstrap =
      run("--steps 2048 --preset cleanrl --truncation bootstrap", "cb");
  EXPECT_NE(paper, terminate);
  EXPECT_NE(cleanrl, bootstrap);
  for (auto [name, value] : {std::pair{"paper", "true"},
                             {"terminate", "false"},
                             {"c", "false"},
                             {"cb", "true"}}) {
    EXPECT_THAT(ReadTextFile(dir + "/runs/" + name + "/config.json"),
                HasSubstr(std::string("\"bootstrap_truncation\": ") + value))
        << name;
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
