// Resume after a real SIGKILL: an in-process run killed mid-way and resumed
// in a new process writes metrics.csv and eval.csv rows equal, byte for
// byte apart from wall-clock columns, to those of an uninterrupted run —
// for each algorithm; a kill inside a checkpoint write; bad resume flags; a
// run directory and checkpoint written by an earlier commit.
#include <poll.h>
#include <signal.h>
#include <sys/inotify.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/run_binary.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using testing::ReadTextFile;
using testing::WithoutWallClock;

int Rows(const std::string& path) {
  const std::vector<std::string> lines =
      absl::StrSplit(ReadTextFile(path), '\n', absl::SkipEmpty());
  return static_cast<int>(lines.size()) - 1;
}

class ResumeTest : public ::testing::TestWithParam<const char*> {};

// Starts `shrinkrl <args> --name cut` in `dir` and kills it with SIGKILL
// once its metrics.csv has `rows` rows (or after 120 s); where exactly it
// dies (mid-update, mid-checkpoint) is up to the race. False if it could
// not be started or did not die of the signal.
bool KillAfterRows(const std::string& args, const std::string& dir, int rows) {
  const int pid = testing::StartShrinkrl(args + " --name cut", dir, "cut.log");
  if (pid <= 0) return false;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (Rows(dir + "/runs/cut/metrics.csv") < rows &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return kill(pid, SIGKILL) == 0 && testing::WaitFor(pid) == -1;
}

TEST_P(ResumeTest, KilledAndResumedRunMatchesUninterruptedRun) {
  const std::string dir = testing::MakeTempDir("resume");
  const std::string args = absl::StrCat(
      "train --in-process --env hopper --algo ", GetParam(),
      " --steps 7000 --batch-steps 500 --inner-iters 3 --subbatches 4 "
      "--eval-every-steps 1500 --eval-steps 300 --mbs-horizon 10 --seed 4");
  ASSERT_EQ(testing::RunShrinkrl(args + " --name full", "", dir).exit_code, 0);

  ASSERT_TRUE(KillAfterRows(args, dir, 4));
  ASSERT_LT(Rows(dir + "/runs/cut/metrics.csv"), 14)
      << "finished before the kill";

  const testing::RunResult resumed =
      testing::RunShrinkrl(args + " --name cut --resume", "", dir);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err << resumed.out;
  EXPECT_THAT(resumed.out, ::testing::HasSubstr("resuming"));
  for (const char* file : {"metrics.csv", "eval.csv", "inner.csv"}) {
    const std::string full =
        WithoutWallClock(ReadTextFile(dir + "/runs/full/" + file));
    EXPECT_FALSE(full.empty());
    EXPECT_EQ(WithoutWallClock(ReadTextFile(dir + "/runs/cut/" + file)), full)
        << file;
  }
}

// Evaluations far longer than an iteration: the evaluator is always
// behind, so the kill finds evaluations submitted and not yet in eval.csv,
// which the checkpoint keeps and the resumed run redoes.
TEST(ResumeEvalTest, EvaluationsInFlightAtAKillAreRedoneOnResume) {
  const std::string dir = testing::MakeTempDir("resume_eval");
  const std::string args =
      "train --in-process --env hopper --algo ppo --steps 4000 "
      "--batch-steps 200 --inner-iters 2 --subbatches 2 "
      "--eval-every-steps 200 --eval-steps 5000 --seed 6";
  ASSERT_EQ(testing::RunShrinkrl(args + " --name full", "", dir).exit_code, 0);
  ASSERT_TRUE(KillAfterRows(args, dir, 6));
  const int iterations = Rows(dir + "/runs/cut/metrics.csv");
  ASSERT_LT(iterations, 20) << "finished before the kill";
  EXPECT_LT(Rows(dir + "/runs/cut/eval.csv"), iterations)
      << "no evaluation was in flight at the kill";
  const testing::RunResult resumed =
      testing::RunShrinkrl(args + " --name cut --resume", "", dir);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err << resumed.out;
  EXPECT_EQ(Rows(dir + "/runs/cut/eval.csv"), 20);
  EXPECT_EQ(WithoutWallClock(ReadTextFile(dir + "/runs/cut/eval.csv")),
            WithoutWallClock(ReadTextFile(dir + "/runs/full/eval.csv")));
}

INSTANTIATE_TEST_SUITE_P(EveryAlgorithm, ResumeTest,
                         ::testing::Values("ppo", "ppo-sts", "ppo-mbs"),
                         [](const auto& info) {
                           std::string name = info.param;
                           std::erase(name, '-');
                           return name;
                         });

// tests/data/resume-ccfa45b: a run written by commit ccfa45b, killed after
// its last row with only the checkpoint of iteration 5 left. Resumed by
// this build it writes the rows that run wrote uninterrupted: the state a
// checkpoint carries, and config.json, are read as that commit wrote them.
// (12-step batches keep every matrix product in Eigen, off OpenBLAS's
// CPU-dependent kernels, so the rows do not depend on the machine.)
TEST(ResumeFlagsTest, ARunOfCommitCcfa45bResumesToTheRowsItWrote) {
  const std::string dir = testing::MakeTempDir("resume_ccfa45b");
  const std::string data = testing::TestDataDir() + "/resume-ccfa45b/ccfa45b";
  std::filesystem::create_directories(dir + "/runs");
  std::filesystem::copy(data, dir + "/runs/ccfa45b",
                        std::filesystem::copy_options::recursive);
  const testing::RunResult resumed = testing::RunShrinkrl(
      "train --in-process --env hopper --algo ppo-sts --batch-steps 12 "
      "--inner-iters 3 --subbatches 4 --eval-every-steps 48 --eval-steps 60 "
      "--seed 3 --steps 120 --name ccfa45b --resume",
      "", dir);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err << resumed.out;
  EXPECT_THAT(resumed.out, ::testing::HasSubstr("after iteration 5"));
  for (const char* file : {"metrics.csv", "eval.csv", "inner.csv"}) {
    const std::string written =
        WithoutWallClock(ReadTextFile(data + "/" + file));
    EXPECT_FALSE(written.empty());
    EXPECT_EQ(WithoutWallClock(ReadTextFile(dir + "/runs/ccfa45b/" + file)),
              written)
        << file;
  }
}

TEST(ResumeFlagsTest, ResumeWithOtherFlagsIsRefusedNamingTheSetting) {
  const std::string dir = testing::MakeTempDir("resume");
  const std::string args =
      "train --in-process --env inverted_pendulum --steps 1000 --batch-steps "
      "500 "
      "--inner-iters 2 --eval-steps 0 --name r";
  ASSERT_EQ(testing::RunShrinkrl(args, "", dir).exit_code, 0);
  const testing::RunResult other =
      testing::RunShrinkrl(args + " --resume --sts-rho 0.97", "", dir);
  EXPECT_EQ(other.exit_code, 2);
  EXPECT_THAT(other.err, ::testing::HasSubstr("sts_rho"));
  // A larger step budget is allowed: the run continues.
  const testing::RunResult longer = testing::RunShrinkrl(
      absl::StrReplaceAll(args, {{"--steps 1000", "--steps 2000"}}) +
          " --resume",
      "", dir);
  EXPECT_EQ(longer.exit_code, 0) << longer.err;
  EXPECT_EQ(Rows(dir + "/runs/r/metrics.csv"), 4);
}

TEST(ResumeFlagsTest, ResumingAMissingRunIsAnError) {
  const testing::RunResult run = testing::RunShrinkrl(
      "train --in-process --env hopper --name nothing --resume");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, ::testing::HasSubstr("does not exist"));
}

// --resume-if-exists (for a service manager that restarts the learner,
// deploy/compose.yaml): fresh when there is no run, resumed when there is
// a checkpoint, refused when the run is finished, and a run without a
// checkpoint is moved aside and started again.
TEST(ResumeFlagsTest, ResumeIfExistsStartsResumesOrRefusesAFinishedRun) {
  const std::string dir = testing::MakeTempDir("resume_if_exists");
  const std::string args =
      "train --in-process --env hopper --batch-steps 500 --inner-iters 2 "
      "--eval-steps 0 --name r --resume-if-exists --steps ";
  const testing::RunResult fresh = testing::RunShrinkrl(args + "1000", "", dir);
  ASSERT_EQ(fresh.exit_code, 0) << fresh.err;
  EXPECT_THAT(fresh.out, ::testing::Not(::testing::HasSubstr("resuming")));
  const testing::RunResult more = testing::RunShrinkrl(args + "2000", "", dir);
  ASSERT_EQ(more.exit_code, 0) << more.err;
  EXPECT_THAT(more.out,
              ::testing::HasSubstr("resuming runs/r after iteration 1"));
  EXPECT_EQ(Rows(dir + "/runs/r/metrics.csv"), 4);
  const testing::RunResult finished =
      testing::RunShrinkrl(args + "2000", "", dir);
  EXPECT_EQ(finished.exit_code, 2);
  EXPECT_THAT(finished.err,
              ::testing::HasSubstr("the run in 'runs/r' is finished (2000 of "
                                   "--steps 2000); raise --steps"));
  EXPECT_EQ(Rows(dir + "/runs/r/metrics.csv"), 4);

  std::filesystem::remove_all(dir + "/runs/r/checkpoints");
  const testing::RunResult again = testing::RunShrinkrl(args + "1000", "", dir);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_THAT(again.err,
              ::testing::HasSubstr("had no readable checkpoint; "
                                   "moved to 'runs/r.no-checkpoint-"));
  EXPECT_EQ(Rows(dir + "/runs/r/metrics.csv"), 2);
}

// A truncated newest checkpoint (a disk that lost its tail) is skipped
// with a line naming it and why, and the run resumes from the one before.
TEST(ResumeFlagsTest, TruncatedNewestCheckpointIsSkippedAndNamed) {
  const std::string dir = testing::MakeTempDir("resume_truncated");
  const std::string args =
      "train --in-process --env hopper --batch-steps 500 --inner-iters 2 "
      "--eval-steps 0 --name c --steps ";
  ASSERT_EQ(testing::RunShrinkrl(args + "1500", "", dir).exit_code, 0);
  const std::string newest = dir + "/runs/c/checkpoints/ckpt-000002.ckpt";
  ASSERT_TRUE(std::filesystem::exists(newest));
  std::filesystem::resize_file(newest, std::filesystem::file_size(newest) / 2);
  const testing::RunResult resumed =
      testing::RunShrinkrl(args + "2000 --resume", "", dir);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_THAT(resumed.out,
              ::testing::HasSubstr("--resume: skipped "
                                   "runs/c/checkpoints/ckpt-000002.ckpt: "));
  EXPECT_THAT(resumed.out,
              ::testing::HasSubstr("resuming runs/c after iteration 1"));
  EXPECT_EQ(Rows(dir + "/runs/c/metrics.csv"), 4);
}

// The newest complete main checkpoint's iteration in `checkpoints`, or -1.
int NewestCheckpoint(const std::string& checkpoints) {
  int newest = -1;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(checkpoints, ec)) {
    const std::string name = e.path().filename().string();
    int iteration = 0;
    if (name.starts_with("ckpt-") && name.ends_with(".ckpt") &&
        absl::SimpleAtoi(name.substr(5, 6), &iteration)) {
      newest = std::max(newest, iteration);
    }
  }
  return newest;
}

// Issue 10, "faults survived": kill -9 of the learner inside a checkpoint's
// write window — when inotify reports the write's temporary file, which is
// still there after the kill. The checkpoint before stays loadable:
// --resume removes the orphan, names it, and continues from that one.
TEST(ResumeFlagsTest, KillInsideACheckpointWriteKeepsThePreviousOne) {
  const std::string dir = testing::MakeTempDir("resume_write_kill");
  // PPO-MBS's in-process model checkpoints hold the dynamics models:
  // megabytes, synced to disk, so the window is wide.
  const std::string args =
      "train --in-process --env hopper --algo ppo-mbs --batch-steps 500 "
      "--inner-iters 2 --eval-steps 0 --mbs-horizon 10 "
      "--mbs-imagined-steps 1000 --name w";
  const std::string checkpoints = dir + "/runs/w/checkpoints";
  std::string orphan;
  int before = -1;
  for (int attempt = 0; attempt < 3 && orphan.empty(); ++attempt) {
    const int pid = testing::StartShrinkrl(
        absl::StrCat(args, " --steps 1000000", attempt > 0 ? " --resume" : ""),
        dir, absl::StrCat("attempt", attempt, ".log"));
    ASSERT_GT(pid, 0);
    const auto until =
        std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (NewestCheckpoint(checkpoints) < 1 &&
           std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    const int fd = inotify_init1(IN_CLOEXEC);
    ASSERT_GE(fd, 0);
    ASSERT_GE(inotify_add_watch(fd, checkpoints.c_str(), IN_CREATE), 0);
    std::string writing;
    while (writing.empty() && std::chrono::steady_clock::now() < until) {
      pollfd p = {.fd = fd, .events = POLLIN, .revents = 0};
      if (poll(&p, 1, 1000) <= 0) continue;
      alignas(inotify_event) char buffer[4096];
      const ssize_t n = read(fd, buffer, sizeof(buffer));
      for (ssize_t at = 0; at < n;) {
        const auto* event = reinterpret_cast<const inotify_event*>(buffer + at);
        const std::string name = event->len > 0 ? event->name : "";
        // The model state's write comes first each iteration, then the
        // learner's (a killed in-process run leaves either).
        if ((name.starts_with(".ckpt-") || name.starts_with(".model-")) &&
            absl::StrContains(name, ".tmp.")) {
          before = NewestCheckpoint(checkpoints);
          kill(pid, SIGKILL);
          writing = name;
          break;
        }
        at += sizeof(inotify_event) + event->len;
      }
    }
    close(fd);
    kill(pid, SIGKILL);
    testing::WaitFor(pid);
    ASSERT_FALSE(writing.empty()) << "no checkpoint write within 120 s";
    if (std::filesystem::exists(checkpoints + "/" + writing)) orphan = writing;
  }
  ASSERT_FALSE(orphan.empty()) << "three kills all missed the write window";
  ASSERT_GE(before, 1);
  const testing::RunResult resumed = testing::RunShrinkrl(
      absl::StrCat(args, " --resume --steps ", (before + 1) * 500 + 1000), "",
      dir);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err << resumed.out;
  EXPECT_THAT(resumed.out, ::testing::HasSubstr(
                               absl::StrCat("removed runs/w/checkpoints/",
                                            orphan, " (an unfinished write)")));
  EXPECT_THAT(resumed.out, ::testing::HasSubstr(absl::StrCat(
                               "resuming runs/w after iteration ", before)));
  EXPECT_FALSE(std::filesystem::exists(checkpoints + "/" + orphan));
  EXPECT_EQ(NewestCheckpoint(checkpoints), before + 2);
}

}  // namespace
}  // namespace shrinkrl
