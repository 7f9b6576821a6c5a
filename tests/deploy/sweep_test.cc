// `shrinkrl sweep` end to end through the real binary: every run of a plan
// with two at once and a CSV row each, finished runs skipped (refused when
// their flags changed), failed runs recorded, a run without a checkpoint
// started again, a sweep killed with SIGKILL resumed exactly, SIGTERM
// passed on to the runs, one sweep at a time per directory, bad plan lines
// named, and the learning-curve plan a valid one.
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/run_binary.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::Contains;
using ::testing::HasSubstr;
using testing::ReadCsv;
using testing::ReadTextFile;
using testing::RunShrinkrl;
using testing::WithoutWallClock;

// A tiny in-process run: four iterations of 500 steps, no evaluation.
constexpr char kTiny[] =
    "--in-process --env hopper --steps 2000 --batch-steps 500 --inner-iters 2 "
    "--eval-steps 0";
// Long enough to be killed mid-way: 14 iterations, with evaluations.
constexpr char kLonger[] =
    "--in-process --env hopper --steps 7000 --batch-steps 500 --inner-iters 3 "
    "--subbatches 4 --eval-every-steps 1500 --eval-steps 300 --seed 4";

void WritePlan(const std::string& dir, const std::string& text) {
  std::ofstream(dir + "/plan") << text;
}

int Rows(const std::string& path) {
  const std::vector<std::string> lines =
      absl::StrSplit(ReadTextFile(path), '\n', absl::SkipEmpty());
  return static_cast<int>(lines.size()) - 1;
}

// Waits up to 120 s for `path` to have `rows` rows.
void AwaitRows(const std::string& path, int rows) {
  const auto until =
      std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (Rows(path) < rows && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// Waits up to 10 s for every process of the group `pgid` to be gone; they
// hold the sweep's lock until then.
bool AwaitGroupGone(int pgid) {
  const auto until =
      std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (kill(-pgid, 0) == 0 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return kill(-pgid, 0) != 0 && errno == ESRCH;
}

// A fresh directory whose plan's one run, `a` (kTiny), has finished.
std::string DirWithRunAFinished() {
  const std::string dir = testing::MakeTempDir("sweep");
  WritePlan(dir, absl::StrCat("a ", kTiny, "\n"));
  const testing::RunResult first = RunShrinkrl("sweep --plan plan", "", dir);
  EXPECT_EQ(first.exit_code, 0) << first.err << first.out;
  return dir;
}

std::string TinyPlan() {
  return absl::StrCat("# three tiny runs\n", "a ", kTiny, " --seed 1\n\n", "b ",
                      kTiny, " --seed 2  # a comment\n", "c ", kTiny,
                      " --algo ppo-sts --seed 3\n");
}

TEST(SweepTest, TwoJobsRunEveryPlanLineAndRecordEachInTheCsv) {
  const std::string dir = testing::MakeTempDir("sweep");
  WritePlan(dir, TinyPlan());
  const testing::RunResult sweep =
      RunShrinkrl("sweep --plan plan --jobs 2", "", dir);
  ASSERT_EQ(sweep.exit_code, 0) << sweep.err << sweep.out;
  const testing::CsvRows rows = ReadCsv(dir + "/runs/sweep.csv");
  ASSERT_EQ(rows.size(), 3u);
  bool shared = false;
  for (const auto& row : rows) {
    EXPECT_EQ(row.at("action"), "fresh") << row.at("name");
    EXPECT_EQ(row.at("result"), "ok") << row.at("name");
    EXPECT_EQ(row.at("exit_code"), "0") << row.at("name");
    EXPECT_GT(std::stod(row.at("wall_s")), 0.0);
    shared = shared || row.at("max_running") == "2";
    EXPECT_EQ(Rows(dir + "/runs/" + row.at("name") + "/metrics.csv"), 4);
  }
  EXPECT_TRUE(shared) << "no two runs overlapped with --jobs 2";
  EXPECT_THAT(ReadTextFile(dir + "/runs/c/logs/train.log"),
              HasSubstr("done: "));
}

TEST(SweepTest, SecondSweepSkipsEveryFinishedRun) {
  const std::string dir = testing::MakeTempDir("sweep");
  WritePlan(dir, TinyPlan());
  ASSERT_EQ(RunShrinkrl("sweep --plan plan --jobs 2", "", dir).exit_code, 0);
  const std::string metrics = ReadTextFile(dir + "/runs/a/metrics.csv");
  const testing::RunResult again =
      RunShrinkrl("sweep --plan plan --jobs 2", "", dir);
  ASSERT_EQ(again.exit_code, 0) << again.err << again.out;
  EXPECT_THAT(again.out, HasSubstr("skip a (finished: 2000 of 2000 steps)"));
  const testing::CsvRows rows = ReadCsv(dir + "/runs/sweep.csv");
  ASSERT_EQ(rows.size(), 6u);
  for (size_t i = 3; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].at("action"), "skip");
    EXPECT_EQ(rows[i].at("result"), "skipped");
  }
  EXPECT_EQ(ReadTextFile(dir + "/runs/a/metrics.csv"), metrics);
}

// A finished run whose line now gives other flags was never run with them:
// refused, with the setting that differs, and counted as a failure.
TEST(SweepTest, FinishedRunOfOtherFlagsIsRefusedNotSkipped) {
  const std::string dir = DirWithRunAFinished();
  WritePlan(dir, absl::StrCat("a ", kTiny, " --sts-rho 0.97\n"));
  const testing::RunResult again = RunShrinkrl("sweep --plan plan", "", dir);
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_THAT(again.out, HasSubstr("refuse a (finished with other flags: "
                                   "the flags differ"));
  EXPECT_THAT(again.out, HasSubstr("sts_rho"));
  const testing::CsvRows rows = ReadCsv(dir + "/runs/sweep.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].at("action"), "refuse");
  EXPECT_EQ(rows[1].at("result"), "failed");
}

// A run that fails (here: resumed with other flags, which train refuses)
// is recorded with its exit code and the reason, and the sweep goes on.
TEST(SweepTest, FailedRunIsRecordedAndTheSweepGoesOn) {
  const std::string dir = DirWithRunAFinished();
  WritePlan(dir,
            absl::StrCat("a --in-process --env hopper --steps 3000 "
                         "--batch-steps 500 --inner-iters 2 --eval-steps 0 "
                         "--sts-rho 0.97\nb ",
                         kTiny, "\n"));
  const testing::RunResult again = RunShrinkrl("sweep --plan plan", "", dir);
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_THAT(again.out, HasSubstr("a failed after "));
  EXPECT_THAT(again.out, HasSubstr("the flags differ"));
  const testing::CsvRows rows = ReadCsv(dir + "/runs/sweep.csv");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[1].at("action"), "resume");
  EXPECT_EQ(rows[1].at("result"), "failed");
  EXPECT_EQ(rows[1].at("exit_code"), "2");
  EXPECT_EQ(rows[2].at("name"), "b");
  EXPECT_EQ(rows[2].at("result"), "ok");
}

// A run directory left without a checkpoint (killed before its first) is
// moved aside, as --resume-if-exists does, and the run starts again.
TEST(SweepTest, RunWithoutACheckpointIsMovedAsideAndStartedAgain) {
  const std::string dir = DirWithRunAFinished();
  std::filesystem::remove_all(dir + "/runs/a/checkpoints");
  const testing::RunResult again = RunShrinkrl("sweep --plan plan", "", dir);
  ASSERT_EQ(again.exit_code, 0) << again.err << again.out;
  EXPECT_THAT(again.err,
              HasSubstr("shrinkrl sweep: 'runs/a' had no readable "
                        "checkpoint; moved to 'runs/a.no-checkpoint-"));
  const testing::CsvRows rows = ReadCsv(dir + "/runs/sweep.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].at("action"), "fresh");
  EXPECT_EQ(rows[1].at("result"), "ok");
  EXPECT_EQ(Rows(dir + "/runs/a/metrics.csv"), 4);
}

TEST(SweepTest, DryRunSaysWhatEachRunWouldDoAndStartsNothing) {
  const std::string dir = testing::MakeTempDir("sweep");
  WritePlan(dir, TinyPlan());
  const testing::RunResult dry =
      RunShrinkrl("sweep --plan plan --dry-run", "", dir);
  ASSERT_EQ(dry.exit_code, 0) << dry.err;
  EXPECT_THAT(dry.out, HasSubstr("a: fresh (new): shrinkrl train --in-process"
                                 " --env hopper"));
  EXPECT_THAT(dry.out, HasSubstr("--seed 3 --name c --out runs\n"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/runs"));
}

// The sweep's whole process group (sweep, train) dies of SIGKILL mid-run;
// the next sweep resumes the run, whose rows then equal an uninterrupted
// run's apart from wall-clock columns.
TEST(SweepTest, SweepKilledMidRunResumesAndMatchesAnUninterruptedRun) {
  const std::string dir = testing::MakeTempDir("sweep_kill");
  ASSERT_EQ(
      RunShrinkrl(absl::StrCat("train ", kLonger, " --name full"), "", dir)
          .exit_code,
      0);
  WritePlan(dir, absl::StrCat("cut ", kLonger, "\n"));
  const int pid =
      testing::StartShrinkrl("sweep --plan plan --out sweep", dir, "first.log",
                             /*own_group=*/true);
  ASSERT_GT(pid, 0);
  AwaitRows(dir + "/sweep/cut/metrics.csv", 4);
  ASSERT_EQ(kill(-pid, SIGKILL), 0);
  testing::WaitFor(pid);
  ASSERT_TRUE(AwaitGroupGone(pid));
  ASSERT_LT(Rows(dir + "/sweep/cut/metrics.csv"), 14)
      << "finished before the kill";

  const testing::RunResult resumed =
      RunShrinkrl("sweep --plan plan --out sweep", "", dir);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err << resumed.out;
  EXPECT_THAT(resumed.out, HasSubstr("start cut (resume: checkpoint at "));
  const testing::CsvRows rows = ReadCsv(dir + "/sweep/sweep.csv");
  ASSERT_EQ(rows.size(), 1u);  // The killed sweep wrote no row.
  EXPECT_EQ(rows[0].at("action"), "resume");
  EXPECT_EQ(rows[0].at("result"), "ok");
  for (const char* file : {"metrics.csv", "eval.csv", "inner.csv"}) {
    const std::string full =
        WithoutWallClock(ReadTextFile(dir + "/runs/full/" + file));
    EXPECT_FALSE(full.empty());
    EXPECT_EQ(WithoutWallClock(ReadTextFile(dir + "/sweep/cut/" + file)), full)
        << file;
  }
}

// SIGTERM to the sweep alone reaches the launcher it started, which stops
// its learner and actor: nothing of the process group is left, the row
// says stopped, and the next sweep resumes the run.
TEST(SweepTest, SigtermStopsEveryProcessAndTheNextSweepResumes) {
  const std::string dir = testing::MakeTempDir("sweep_term");
  WritePlan(dir,
            "d --env hopper --steps 10000 --batch-steps 500 --inner-iters 2 "
            "--eval-steps 0\n");
  const int pid =
      testing::StartShrinkrl("sweep --plan plan", dir, "first.log", true);
  ASSERT_GT(pid, 0);
  AwaitRows(dir + "/runs/d/metrics.csv", 2);
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  EXPECT_EQ(testing::WaitFor(pid), 130) << ReadTextFile(dir + "/first.log");
  errno = 0;
  EXPECT_EQ(kill(-pid, 0), -1);
  EXPECT_EQ(errno, ESRCH) << "a process of the sweep outlived it";
  ASSERT_LT(Rows(dir + "/runs/d/metrics.csv"), 20) << "finished before";
  testing::CsvRows rows = ReadCsv(dir + "/runs/sweep.csv");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].at("result"), "stopped");

  const testing::RunResult again = RunShrinkrl("sweep --plan plan", "", dir);
  ASSERT_EQ(again.exit_code, 0) << again.err << again.out;
  rows = ReadCsv(dir + "/runs/sweep.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].at("action"), "resume");
  EXPECT_EQ(rows[1].at("result"), "ok");
  EXPECT_EQ(Rows(dir + "/runs/d/metrics.csv"), 20);
}

TEST(SweepTest, SecondSweepOnTheSameOutIsRefusedWhileTheFirstRuns) {
  const std::string dir = testing::MakeTempDir("sweep_lock");
  WritePlan(dir, absl::StrCat("cut ", kLonger, "\n"));
  const int pid =
      testing::StartShrinkrl("sweep --plan plan", dir, "first.log", true);
  ASSERT_GT(pid, 0);
  AwaitRows(dir + "/runs/cut/metrics.csv", 1);
  const testing::RunResult second = RunShrinkrl("sweep --plan plan", "", dir);
  kill(-pid, SIGKILL);
  testing::WaitFor(pid);
  EXPECT_EQ(second.exit_code, 2);
  EXPECT_THAT(second.err, HasSubstr("is still running on 'runs'"));
  EXPECT_TRUE(AwaitGroupGone(pid));
}

// The runs hold the lock too: with the sweep killed and its run still
// alive, a new sweep is refused. The run is the train launcher, stopped so
// that it cannot wind down first; a shell between the test and the sweep
// stays in the group (as `sleep`, once the sweep is gone) until the test
// ends, so that the sweep's death does not orphan the group (which would
// send the stopped launcher SIGHUP and SIGCONT, and let it stop).
TEST(SweepTest, RunOfAKilledSweepStillHoldsItsDirectory) {
  const std::string dir = testing::MakeTempDir("sweep_lock");
  // Far more iterations than the test takes to stop the run: a run that
  // could finish in the moments between its first metrics row and the
  // SIGSTOP (20 iterations could, on a loaded machine) would leave nothing
  // to stop.
  WritePlan(dir,
            "d --env hopper --steps 400000 --batch-steps 500 --inner-iters 2 "
            "--eval-steps 0\n");
  const std::string command =
      absl::StrCat("cd '", dir, "' && '", testing::BinaryDir(),
                   "/deploy/shrinkrl' sweep --plan plan > first.log 2>&1; "
                   "exec sleep 120");
  const pid_t shell = fork();
  if (shell == 0) {
    setpgid(0, 0);
    execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  ASSERT_GT(shell, 0);
  setpgid(shell, shell);
  AwaitRows(dir + "/runs/d/metrics.csv", 1);
  const std::string log = ReadTextFile(dir + "/first.log");
  const size_t at = log.find("; pid ");
  ASSERT_NE(at, std::string::npos) << log;
  const int run = std::stoi(log.substr(at + 6));
  const std::string parent = ReadTextFile(absl::StrCat("/proc/", run, "/stat"));
  const std::vector<std::string> stat =
      absl::StrSplit(parent.substr(parent.rfind(')') + 2), ' ');
  const int sweep = std::stoi(stat.at(1));  // The run's parent.
  ASSERT_NE(sweep, shell);
  ASSERT_EQ(kill(run, SIGSTOP), 0);
  // Only once the run is stopped (state T): a SIGTERM the sweep's death
  // sends it before then could still end it.
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(30);
  const auto state = [run] {
    const std::string now = ReadTextFile(absl::StrCat("/proc/", run, "/stat"));
    return now.substr(now.rfind(')') + 2, 1);
  };
  while (state() != "T" && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(state(), "T");
  ASSERT_EQ(kill(sweep, SIGKILL), 0);
  // The shell reaps the sweep.
  while (kill(sweep, 0) == 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_NE(kill(sweep, 0), 0) << "the killed sweep is still there";
  const testing::RunResult second = RunShrinkrl("sweep --plan plan", "", dir);
  kill(-shell, SIGKILL);
  testing::WaitFor(shell);
  EXPECT_EQ(second.exit_code, 2) << second.out;
  EXPECT_THAT(second.err, HasSubstr("is still running on 'runs'"));
  EXPECT_TRUE(AwaitGroupGone(shell));
}

TEST(SweepTest, BadPlanLineIsRefusedNamingTheLineAndWhatWasExpected) {
  for (const auto& [line, expected] :
       std::vector<std::pair<std::string, std::string>>{
           {"--env hopper", "'--env' is not a run name"},
           {"x --env nope", "unknown task 'nope'"},
           {"x --env hopper --bogus 1", "--bogus"},
           {"x --env hopper --name y", "--name is the sweep's to set"},
           {"x --env hopper --resume", "--resume is the sweep's to set"},
           {"x --batch-steps 1", "--batch-steps"},
           {"a --env hopper", "run name 'a' is used on line 2 already"}}) {
    const std::string dir = testing::MakeTempDir("sweep_bad");
    WritePlan(dir, absl::StrCat("# plan\na --env hopper\n", line, "\n"));
    const testing::RunResult run = RunShrinkrl("sweep --plan plan", "", dir);
    EXPECT_EQ(run.exit_code, 2) << line;
    EXPECT_THAT(run.err, HasSubstr("plan:3: ")) << line;
    EXPECT_THAT(run.err, HasSubstr(expected)) << line << ": " << run.err;
    EXPECT_FALSE(std::filesystem::exists(dir + "/runs")) << line;
  }
}

// A plan in tests/bench/sweeps stays in step with its generator and with
// the train flags: every line is a run the sweep accepts. Returns the dry
// run's lines.
std::vector<std::string> CheckGeneratedPlan(const std::string& plan_name,
                                            const std::string& generator) {
  const std::string sweeps = testing::TestDataDir() + "/../bench/sweeps";
  const std::string plan = ReadTextFile(sweeps + "/" + plan_name);
  std::string generated;
  std::FILE* pipe =
      popen(absl::StrCat("bash '", sweeps, "/", generator, "'").c_str(), "r");
  EXPECT_NE(pipe, nullptr);
  if (pipe == nullptr) return {};
  char buffer[4096];
  for (size_t n; (n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0;) {
    generated.append(buffer, n);
  }
  EXPECT_EQ(pclose(pipe), 0);
  EXPECT_EQ(generated, plan) << "run " << generator << " > " << plan_name;
  const testing::RunResult dry = RunShrinkrl(
      absl::StrCat("sweep --dry-run --plan '", sweeps, "/", plan_name, "'"));
  EXPECT_EQ(dry.exit_code, 0) << dry.err;
  return absl::StrSplit(dry.out, '\n', absl::SkipEmpty());
}

// The learning-curve plan: 180 runs on six tasks, 10 of the cleanrl preset
// with bootstrapped time limits, and 12 of Appendix B.
TEST(SweepTest, PaperPlanIsItsGeneratorsOutputAndEveryLineIsAccepted) {
  const std::vector<std::string> lines =
      CheckGeneratedPlan("paper.plan", "make_paper_plan.sh");
  EXPECT_EQ(lines.size(), 202u);
  EXPECT_THAT(lines,
              Contains(HasSubstr("pusher-ppo-mbs-calibrated-s4: fresh (new): "
                                 "shrinkrl train --in-process --env pusher")));
  EXPECT_THAT(lines, Contains(HasSubstr(
                         "pusher-ppo-cleanrl-bootstrap-s4: fresh (new): "
                         "shrinkrl train --in-process --env pusher --steps "
                         "1000000 --seed 4 --algo ppo --preset cleanrl "
                         "--truncation bootstrap")));
  EXPECT_THAT(lines,
              Contains(HasSubstr("humanoid-ppo-sts-s2: fresh (new): shrinkrl "
                                 "train --in-process --env humanoid")));
}

// The Hopper ablations: 81 runs, the last flag of each its ablation.
TEST(SweepTest, AblationPlanIsItsGeneratorsOutputAndEveryLineIsAccepted) {
  const std::vector<std::string> lines =
      CheckGeneratedPlan("ablations.plan", "make_ablation_plan.sh");
  EXPECT_EQ(lines.size(), 81u);
  EXPECT_THAT(lines,
              Contains(HasSubstr("hopper-ppo-mbs-start-buffer-s2: fresh "
                                 "(new): shrinkrl train --in-process --env "
                                 "hopper --steps 1000000 --seed 2 --algo "
                                 "ppo-mbs --mbs-start-states buffer")));
  EXPECT_THAT(lines,
              Contains(HasSubstr("hopper-ppo-mbs-horizon80-s2: fresh (new): "
                                 "shrinkrl train --in-process --env hopper "
                                 "--steps 1000000 --seed 2 --algo ppo-mbs "
                                 "--mbs-horizon 80")));
}

// Issue 34's runs of the paper's own protocol: the tuning grid on seeds
// 0-2 (72), the default cells' seeds 3-4 (6), the KL form (15), Reacher at
// the paper's cadence (20) and HalfCheetah's held-out seeds (10).
TEST(SweepTest, ProtocolPlanIsItsGeneratorsOutputAndEveryLineIsAccepted) {
  const std::vector<std::string> lines =
      CheckGeneratedPlan("protocol.plan", "make_protocol_plan.sh");
  EXPECT_EQ(lines.size(), 123u);
  EXPECT_THAT(lines, Contains(HasSubstr(
                         "walker2d-ppo-lr1e-4-m40-s2: fresh (new): shrinkrl "
                         "train --in-process --env walker2d --steps 1000000 "
                         "--seed 2 --algo ppo --policy-lr 1e-4 --inner-iters "
                         "40")));
  EXPECT_THAT(lines, Contains(HasSubstr(
                         "reacher-ppo-mbs-cadence-s19: fresh (new): shrinkrl "
                         "train --in-process --env reacher --steps 300000 "
                         "--seed 19 --algo ppo-mbs --eval-every-steps 5000 "
                         "--eval-steps 25000")));
  EXPECT_THAT(lines, Contains(HasSubstr("hopper-ppo-mbs-kl-s4: fresh (new)")));
}

// The grid's selected cells (docs/results-protocol, seeds 0-2) on the
// fresh seeds 10-14: four cells, five seeds.
TEST(SweepTest, HeldOutPlanIsItsGeneratorsOutputAndEveryLineIsAccepted) {
  const std::vector<std::string> lines =
      CheckGeneratedPlan("heldout.plan", "make_heldout_plan.sh");
  EXPECT_EQ(lines.size(), 20u);
  EXPECT_THAT(lines, Contains(HasSubstr(
                         "walker2d-ppo-lr1e-3-m20-s14: fresh (new): shrinkrl "
                         "train --in-process --env walker2d --steps 1000000 "
                         "--seed 14 --algo ppo --policy-lr 1e-3 --inner-iters "
                         "20")));
  EXPECT_THAT(lines, Contains(HasSubstr(
                         "hopper-ppo-mbs-tp80-s10: fresh (new): shrinkrl "
                         "train --in-process --env hopper --steps 1000000 "
                         "--seed 10 --algo ppo-mbs --mbs-horizon 80")));
}

}  // namespace
}  // namespace shrinkrl
