// The distributed runtime end to end with real processes on loopback:
// `shrinkrl train` starting a model server, a learner and two actors; the
// same batches as the in-process run for a seed; resume; Ctrl-C leaving no
// process behind; an actor that rejoins a restarted learner; a learner
// that outlives its model server; a subscriber that never pushes; the
// health check.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "common/envs/env.h"
#include "common/rpc/rpc.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "proto/learner.grpc.pb.h"
#include "tests/support/http_client.h"
#include "tests/support/run_binary.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;
using testing::ReadTextFile;
using testing::RunShrinkrl;
using testing::WithoutWallClock;

using Rows = testing::CsvRows;
using testing::ReadCsv;

double Number(const std::string& text) {
  double v = 0.0;
  EXPECT_TRUE(absl::SimpleAtod(text, &v)) << "'" << text << "'";
  return v;
}

// Waits until `done` or `seconds` passed; whether it became true.
template <typename F>
bool WaitUntil(F done, int seconds) {
  const auto until =
      std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
  while (std::chrono::steady_clock::now() < until) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return done();
}

// The port a server wrote to its --port-file within 60 s, or 0.
int WaitForPortFile(const std::string& path) {
  int port = 0;
  WaitUntil(
      [&] {
        return absl::SimpleAtoi(absl::StripAsciiWhitespace(ReadTextFile(path)),
                                &port);
      },
      60);
  return port;
}

// Processes (other than this test) whose working directory is `dir`: the
// launcher and every child it started there.
std::vector<int> ProcessesIn(const std::string& dir) {
  std::vector<int> pids;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    int pid = 0;
    if (!absl::SimpleAtoi(entry.path().filename().string(), &pid) ||
        pid == getpid()) {
      continue;
    }
    std::error_code ec;
    const auto cwd = std::filesystem::read_symlink(entry.path() / "cwd", ec);
    if (!ec && std::filesystem::equivalent(cwd, dir, ec)) pids.push_back(pid);
  }
  return pids;
}

// The one process in `dir` whose command line holds `binary` and then
// `flag` (e.g. "shrinkrl-actor", "--actor-id 1"), or 0.
int ProcessIn(const std::string& dir, const std::string& binary,
              const std::string& flag = "") {
  int found = 0;
  for (int pid : ProcessesIn(dir)) {
    std::string cmdline = ReadTextFile(absl::StrCat("/proc/", pid, "/cmdline"));
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (cmdline.find("/" + binary + " ") != std::string::npos &&
        (flag.empty() || cmdline.find(" " + flag + " ") != std::string::npos)) {
      EXPECT_EQ(found, 0) << "two processes match " << binary << " " << flag;
      found = pid;
    }
  }
  return found;
}

constexpr char kSmall[] =
    "--env hopper --batch-steps 500 --inner-iters 3 "
    "--subbatches 4 --actors 2 --eval-every-steps 1500 --eval-steps 300 "
    "--mbs-horizon 10 --seed 4";

class DistributedTest : public ::testing::TestWithParam<const char*> {};

// docs/design.md §1: the distributed run differs from the in-process one only
// in scheduling, which flow control keeps from changing what a batch holds — so
// with --max-policy-lag 0 (and the model trained in step, for PPO-MBS) every
// deterministic column is equal.
TEST_P(DistributedTest, RunMatchesTheInProcessRun) {
  const std::string dir = testing::MakeTempDir("distributed");
  const std::string algo = GetParam();
  const std::string args =
      absl::StrCat("train ", kSmall, " --steps 2500 --algo ", algo);
  const testing::RunResult local =
      RunShrinkrl(args + " --in-process --name local", "", dir);
  ASSERT_EQ(local.exit_code, 0) << local.err;
  const testing::RunResult remote =
      RunShrinkrl(args + " --sync-model --name remote", "", dir);
  ASSERT_EQ(remote.exit_code, 0) << remote.err << remote.out;
  // Each process's peak resident set, as the kernel counted it.
  EXPECT_THAT(local.out,
              ::testing::ContainsRegex("peak RSS: in-process [1-9][0-9]* MiB"));
  EXPECT_THAT(remote.out,
              ::testing::ContainsRegex("peak RSS: .*learner [1-9][0-9]* MiB, "
                                       "actor-0 [1-9][0-9]* MiB"));

  const std::string run = dir + "/runs/remote";
  EXPECT_EQ(WithoutWallClock(ReadTextFile(run + "/metrics.csv")),
            WithoutWallClock(ReadTextFile(dir + "/runs/local/metrics.csv")));
  EXPECT_EQ(WithoutWallClock(ReadTextFile(run + "/eval.csv")),
            WithoutWallClock(ReadTextFile(dir + "/runs/local/eval.csv")));

  // What the run itself must show: versions advance, batches add up, the
  // shrinkage weight is a weight, MBS imagines once it has a model.
  const Rows rows = ReadCsv(run + "/metrics.csv");
  ASSERT_EQ(rows.size(), 5u);
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].at("iteration"), absl::StrCat(i));
    EXPECT_EQ(rows[i].at("env_steps"), absl::StrCat(500 * (i + 1)));
    EXPECT_EQ(rows[i].at("stale_steps"), "0");
    if (!rows[i].at("alpha").empty()) {
      EXPECT_GE(Number(rows[i].at("alpha")), 0.0);
      EXPECT_LE(Number(rows[i].at("alpha")), 1.0);
    }
    if (algo == "ppo-mbs" && i > 0) {
      EXPECT_GT(Number(rows[i].at("imag_steps")), 0) << "iteration " << i;
      EXPECT_EQ(rows[i].at("fallback"), "0");
    }
  }
  // Both actors contributed their quota to every batch, nothing was
  // rejected or stale, and every process left a log.
  const std::string log = ReadTextFile(run + "/logs/learner.log");
  EXPECT_THAT(log, HasSubstr("chunks accepted"));
  EXPECT_THAT(log, HasSubstr("rejected 0 stale 0 (0 steps); steps by actor "
                             "0=1250 1=1250"));
  for (const char* name : {"actor-0", "actor-1"}) {
    EXPECT_THAT(ReadTextFile(run + "/logs/" + name + ".log"),
                HasSubstr("the learner finished the run; 1250 steps"));
  }
  if (algo == "ppo-mbs") {
    EXPECT_THAT(ReadTextFile(run + "/logs/model-server.log"),
                HasSubstr("snapshot"));
  }
  EXPECT_FALSE(
      testing::ReadTextFile(run + "/checkpoints/ckpt-000004.ckpt").empty());
}

INSTANTIATE_TEST_SUITE_P(Algos, DistributedTest,
                         ::testing::Values("ppo", "ppo-sts", "ppo-mbs"),
                         [](const auto& info) {
                           std::string name = info.param;
                           std::erase(name, '-');
                           return name;
                         });

// --dynamics-*: the launcher gives the model server the run's ensemble, so
// the distributed run still matches the in-process one, and the ensemble's
// rollouts are not the single model's.
TEST(DistributedRunTest, EnsembleRunMatchesTheInProcessRun) {
  const std::string dir = testing::MakeTempDir("ensemble");
  const std::string args = absl::StrCat(
      "train ", kSmall, " --steps 2500 --algo ppo-mbs --dynamics-ensemble 3 ",
      "--dynamics-elites 2 --dynamics-head gaussian");
  const testing::RunResult local =
      RunShrinkrl(args + " --in-process --name local", "", dir);
  ASSERT_EQ(local.exit_code, 0) << local.err;
  const testing::RunResult remote =
      RunShrinkrl(args + " --sync-model --name remote", "", dir);
  ASSERT_EQ(remote.exit_code, 0) << remote.err << remote.out;
  const testing::RunResult single = RunShrinkrl(
      absl::StrCat("train ", kSmall,
                   " --steps 2500 --algo ppo-mbs --in-process --name single"),
      "", dir);
  ASSERT_EQ(single.exit_code, 0) << single.err;
  const std::string metrics =
      WithoutWallClock(ReadTextFile(dir + "/runs/remote/metrics.csv"));
  EXPECT_EQ(metrics,
            WithoutWallClock(ReadTextFile(dir + "/runs/local/metrics.csv")));
  EXPECT_NE(metrics,
            WithoutWallClock(ReadTextFile(dir + "/runs/single/metrics.csv")));
  EXPECT_THAT(ReadTextFile(dir + "/runs/remote/logs/model-server.log"),
              HasSubstr("an ensemble of 3 gaussian dynamics models, 2 elites"));
  EXPECT_THAT(ReadTextFile(dir + "/runs/local/config.json"),
              HasSubstr("\"dynamics_ensemble\": 3"));
}

// common/rpc/security.h: `--secure` puts every channel (actors to learner,
// learner to model server) under mutual TLS with a token, and changes
// nothing a run computes.
TEST(DistributedRunTest, SecureRunMatchesTheInProcessRun) {
  const std::string dir = testing::MakeTempDir("secure");
  const std::string args =
      absl::StrCat("train ", kSmall, " --steps 1500 --algo ppo-mbs");
  const testing::RunResult local =
      RunShrinkrl(args + " --in-process --name local", "", dir);
  ASSERT_EQ(local.exit_code, 0) << local.err;
  const testing::RunResult secure =
      RunShrinkrl(args + " --sync-model --secure --name secure", "", dir);
  ASSERT_EQ(secure.exit_code, 0) << secure.err << secure.out;
  const std::string run = dir + "/runs/secure";
  EXPECT_EQ(WithoutWallClock(ReadTextFile(run + "/metrics.csv")),
            WithoutWallClock(ReadTextFile(dir + "/runs/local/metrics.csv")));
  EXPECT_THAT(ReadTextFile(run + "/logs/learner.log"),
              HasSubstr("(mutual TLS, token; run "));
  EXPECT_THAT(ReadTextFile(run + "/logs/model-server.log"),
              HasSubstr("(mutual TLS, token; state in"));
  EXPECT_FALSE(ReadTextFile(run + "/tls/token").empty());
}

// --keep-checkpoint-every 2 on a 7-iteration PPO-MBS run: the learner's
// checkpoints and the model server's snapshots of iterations 0, 2 and 4
// stay beside the newest three (4, 5, 6), in one process and with the
// model server a process of its own (the launcher passes the flag on).
class KeepCheckpointsTest : public ::testing::TestWithParam<const char*> {};

TEST_P(KeepCheckpointsTest, KeepsEveryNthIterationOfLearnerAndModelServer) {
  const std::string dir = testing::MakeTempDir("keep_checkpoints");
  const testing::RunResult run = RunShrinkrl(
      absl::StrCat("train ", kSmall, " --algo ppo-mbs --steps 3500 ",
                   "--keep-checkpoint-every 2 --name k ", GetParam()),
      "", dir);
  ASSERT_EQ(run.exit_code, 0) << run.err << run.out;
  std::vector<std::string> files;
  for (const auto& entry :
       std::filesystem::directory_iterator(dir + "/runs/k/checkpoints")) {
    const std::string name = entry.path().filename().string();
    if (!name.starts_with("buffer-") && name.ends_with(".ckpt")) {
      files.push_back(name);  // Not the replay buffer's segment files.
    }
  }
  std::sort(files.begin(), files.end());
  EXPECT_THAT(files,
              ::testing::ElementsAre("ckpt-000000.ckpt", "ckpt-000002.ckpt",
                                     "ckpt-000004.ckpt", "ckpt-000005.ckpt",
                                     "ckpt-000006.ckpt", "model-000000.ckpt",
                                     "model-000002.ckpt", "model-000004.ckpt",
                                     "model-000005.ckpt", "model-000006.ckpt"));
}

INSTANTIATE_TEST_SUITE_P(Modes, KeepCheckpointsTest,
                         ::testing::Values("--in-process", "--sync-model"),
                         [](const auto& info) {
                           return std::string(info.param) == "--in-process"
                                      ? "InProcess"
                                      : "Distributed";
                         });

// --sync-model: in background mode the newest snapshot may hold the state
// from before a training still in flight, which the restored server
// re-runs while the resumed iteration falls back (model_server_test.cc).
TEST(DistributedRunTest, ResumeContinuesFromTheSavedIteration) {
  const std::string dir = testing::MakeTempDir("distributed_resume");
  const std::string args =
      absl::StrCat("train ", kSmall, " --algo ppo-mbs --sync-model --name r");
  const testing::RunResult first =
      RunShrinkrl(absl::StrCat(args, " --steps 1500"), "", dir);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const testing::RunResult resumed =
      RunShrinkrl(absl::StrCat(args, " --steps 2500 --resume"), "", dir);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err << resumed.out;
  EXPECT_THAT(resumed.out, HasSubstr("after iteration 2 (1500 steps)"));
  const Rows rows = ReadCsv(dir + "/runs/r/metrics.csv");
  ASSERT_EQ(rows.size(), 5u);
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].at("iteration"), absl::StrCat(i));
    EXPECT_EQ(rows[i].at("env_steps"), absl::StrCat(500 * (i + 1)));
  }
  // The model server restored its state: the resumed iterations imagine.
  EXPECT_GT(Number(rows[3].at("imag_steps")), 0);
  EXPECT_THAT(ReadTextFile(dir + "/runs/r/logs/model-server.log"),
              HasSubstr("restored"));
}

// --mbs-strict: iteration 0 forwards its batch first (the paper's order),
// so the first model is training in the background on those 5 000
// transitions when the learner imagines, and the learner waits for it
// instead of falling back. (Without --mbs-strict iteration 0 falls back
// here.)
TEST(DistributedRunTest, StrictMbsWaitsForTheFirstModel) {
  const std::string dir = testing::MakeTempDir("distributed_strict");
  const testing::RunResult run = RunShrinkrl(
      "train --env hopper --algo ppo-mbs --mbs-strict --steps 10000 "
      "--batch-steps 5000 --inner-iters 1 --subbatches 4 --actors 2 "
      "--eval-steps 0 --mbs-horizon 10 --checkpoint-every 100 --name s",
      "", dir);
  ASSERT_EQ(run.exit_code, 0) << run.err << run.out;
  const Rows rows = ReadCsv(dir + "/runs/s/metrics.csv");
  ASSERT_EQ(rows.size(), 2u);
  for (const auto& row : rows) {
    EXPECT_EQ(row.at("fallback"), "0");
    EXPECT_GT(Number(row.at("imag_steps")), 0);
  }
}

// SIGINT (Ctrl-C) or SIGTERM (a service manager) to the launcher: every
// child it started ends (checked by their pids, recorded before), the
// newest checkpoint is whole and evaluates, and the launcher says how to
// continue.
class LauncherSignalTest : public ::testing::TestWithParam<int> {};

TEST_P(LauncherSignalTest, StopsEveryProcessAndKeepsTheCheckpoint) {
  const std::string dir = testing::MakeTempDir("distributed_interrupt");
  const std::string args = absl::StrCat(
      "train ", kSmall, " --algo ppo-mbs --steps 1000000 --name i");
  const int pid = testing::StartShrinkrl(args, dir, "launcher.log");
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(WaitUntil(
      [&] { return ReadCsv(dir + "/runs/i/metrics.csv").size() >= 2; }, 120))
      << ReadTextFile(dir + "/launcher.log");
  const std::vector<int> children = ProcessesIn(dir);
  EXPECT_GE(children.size(), 5u);  // Launcher + 4 children.
  ASSERT_EQ(kill(pid, GetParam()), 0);
  EXPECT_EQ(testing::WaitFor(pid), 130);
  const auto alive = [&] {
    int n = 0;
    for (int child : children) {
      // A zombie has no cwd left; only a running process counts.
      n += std::filesystem::exists(absl::StrCat("/proc/", child, "/cwd"));
    }
    return n;
  };
  EXPECT_TRUE(WaitUntil([&] { return alive() == 0; }, 10))
      << "left running: " << alive();
  EXPECT_THAT(ReadTextFile(dir + "/launcher.log"), HasSubstr("--resume"));
  for (const auto& e :
       std::filesystem::directory_iterator(dir + "/runs/i/checkpoints")) {
    EXPECT_FALSE(e.path().filename().string().starts_with("."))
        << "unfinished write left: " << e.path();
  }
  const testing::RunResult eval =
      RunShrinkrl("eval runs/i --episodes 1", "", dir);
  EXPECT_EQ(eval.exit_code, 0) << eval.err;
}

INSTANTIATE_TEST_SUITE_P(Signals, LauncherSignalTest,
                         ::testing::Values(SIGINT, SIGTERM),
                         [](const auto& info) {
                           return std::string(info.param == SIGINT ? "Sigint"
                                                                   : "Sigterm");
                         });

// Issue 10, defect 2: under `shrinkrl train`, kill -9 of an actor and of
// the model server no longer ends the run: the launcher starts both again
// (the model server on its port, from its newest snapshot), says so, and
// training goes on with the restarted actor in the batches.
TEST(DistributedRunTest, LauncherRestartsAKilledActorAndModelServer) {
  const std::string dir = testing::MakeTempDir("distributed_restart");
  const int pid = testing::StartShrinkrl(
      absl::StrCat("train ", kSmall,
                   " --algo ppo-mbs --steps 1000000 --name k"),
      dir, "launcher.log");
  ASSERT_GT(pid, 0);
  const std::string metrics = dir + "/runs/k/metrics.csv";
  ASSERT_TRUE(WaitUntil([&] { return ReadCsv(metrics).size() >= 2; }, 120))
      << ReadTextFile(dir + "/launcher.log");
  const int actor = ProcessIn(dir, "shrinkrl-actor", "--actor-id 1");
  const int model_server = ProcessIn(dir, "shrinkrl-model-server");
  ASSERT_GT(actor, 0);
  ASSERT_GT(model_server, 0);
  ASSERT_EQ(kill(actor, SIGKILL), 0);
  ASSERT_EQ(kill(model_server, SIGKILL), 0);
  const size_t before = ReadCsv(metrics).size();
  // Five more iterations while the launcher runs on.
  EXPECT_TRUE(
      WaitUntil([&] { return ReadCsv(metrics).size() >= before + 5; }, 120))
      << ReadTextFile(dir + "/launcher.log");
  const std::string log = ReadTextFile(dir + "/launcher.log");
  EXPECT_THAT(log, HasSubstr("actor-1 exited with code 137 (signal 9); "
                             "restarting it"));
  EXPECT_THAT(log, HasSubstr("model-server exited with code 137 (signal 9); "
                             "restarting it"));
  // The restarted model server serves the run's newest snapshot.
  EXPECT_THAT(ReadTextFile(dir + "/runs/k/logs/model-server.log"),
              HasSubstr("restored model-"));
  const int restarted = ProcessIn(dir, "shrinkrl-actor", "--actor-id 1");
  EXPECT_GT(restarted, 0);
  EXPECT_NE(restarted, actor);
  EXPECT_GT(ProcessIn(dir, "shrinkrl-model-server"), 0);
  const std::vector<std::string> connections =
      absl::StrSplit(ReadTextFile(dir + "/runs/k/logs/actor-1.log"),
                     "connected to the learner");
  EXPECT_GE(connections.size(), 3u);  // Once per process.
  ASSERT_EQ(kill(pid, SIGINT), 0);
  EXPECT_EQ(testing::WaitFor(pid), 130);
  EXPECT_TRUE(WaitUntil([&] { return ProcessesIn(dir).empty(); }, 10));
}

// A model server killed after its snapshot of an iteration is on disk and
// before it answers for it (tests/support/faults/): the restarted server
// answers the learner's retried Snapshot with that snapshot, and the run
// goes on to its end.
TEST(DistributedRunTest, ModelServerKilledBeforeAnsweringASnapshotLosesNoRun) {
  const std::string dir = testing::MakeTempDir("distributed_snapshot_kill");
  const std::string mark = dir + "/fault-fired";
  setenv("LD_PRELOAD", SHRINKRL_FAULT_KILL_AFTER_RENAME, 1);
  setenv("SHRINKRL_FAULT_RENAMED_ONTO", "/model-000003.ckpt", 1);
  setenv("SHRINKRL_FAULT_MARK", mark.c_str(), 1);
  const testing::RunResult run = RunShrinkrl(
      absl::StrCat("train ", kSmall, " --algo ppo-mbs --steps 3000 --name s"),
      "", dir);
  for (const char* name :
       {"LD_PRELOAD", "SHRINKRL_FAULT_RENAMED_ONTO", "SHRINKRL_FAULT_MARK"}) {
    unsetenv(name);
  }
  ASSERT_TRUE(std::filesystem::exists(mark)) << "the fault did not fire";
  EXPECT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("model-server exited with code 137 (signal "
                                 "9); restarting it"));
  EXPECT_THAT(
      ReadTextFile(dir + "/runs/s/logs/model-server.log"),
      HasSubstr(
          "snapshot model-000003 was written before this process started"));
  EXPECT_EQ(ReadCsv(dir + "/runs/s/metrics.csv").size(), 6u);
}

// Ports the kernel gives out are not handed out again at once, so a port
// just freed by a server is a fine fixed port for its successor.
TEST(DistributedRunTest, ActorRejoinsARestartedLearner) {
  const std::string dir = testing::MakeTempDir("distributed_rejoin");
  const std::string learner_args =
      "--env hopper --algo ppo --steps 1000000 --batch-steps 500 "
      "--inner-iters 2 --eval-steps 0 --actors 1 --name j";
  const int learner = testing::StartProgram(
      "shrinkrl-learner",
      learner_args + " --listen 127.0.0.1:0 --port-file port", dir,
      "learner1.log");
  const int port = WaitForPortFile(dir + "/port");
  ASSERT_GT(port, 0);
  const int actor = testing::StartProgram(
      "shrinkrl-actor",
      absl::StrCat("--env hopper --actor-id 0 --learner 127.0.0.1:", port), dir,
      "actor.log");
  const std::string metrics = dir + "/runs/j/metrics.csv";
  ASSERT_TRUE(WaitUntil([&] { return ReadCsv(metrics).size() >= 2; }, 120));
  ASSERT_EQ(kill(learner, SIGKILL), 0);
  testing::WaitFor(learner);
  ASSERT_TRUE(WaitUntil(
      [&] {
        return ReadTextFile(dir + "/actor.log").find("retrying") !=
               std::string::npos;
      },
      30));
  const size_t before = ReadCsv(metrics).size();
  const int again = testing::StartProgram(
      "shrinkrl-learner",
      absl::StrCat(learner_args, " --resume --listen 127.0.0.1:", port), dir,
      "learner2.log");
  // Within 30 s the actor is back and batches grow again.
  EXPECT_TRUE(
      WaitUntil([&] { return ReadCsv(metrics).size() > before + 1; }, 30))
      << ReadTextFile(dir + "/learner2.log")
      << ReadTextFile(dir + "/actor.log");
  kill(again, SIGTERM);
  EXPECT_EQ(testing::WaitFor(again), 0);
  kill(actor, SIGTERM);
  EXPECT_EQ(testing::WaitFor(actor), 0);
  const std::string actor_log = ReadTextFile(dir + "/actor.log");
  EXPECT_THAT(actor_log, HasSubstr("attempt 1"));
  const std::vector<std::string> parts =
      absl::StrSplit(actor_log, "connected to the learner");
  EXPECT_GE(parts.size(), 3u) << actor_log;  // Connected twice.
}

// Issue 36: a plain gRPC client subscribes with a free id and the right
// spec hash, takes the whole first grant and never pushes; the learner's
// one real actor carries the run on once --grant-timeout (2 s) has passed,
// and the client keeps its subscription.
TEST(DistributedRunTest, ASubscriberThatNeverPushesDoesNotStallTheRun) {
  const std::string dir = testing::MakeTempDir("distributed_silent");
  const int learner = testing::StartProgram(
      "shrinkrl-learner",
      "--env hopper --algo ppo --steps 1000000 --batch-steps 500 "
      "--inner-iters 2 --eval-steps 0 --actors 1 --grant-timeout 2 --name s "
      "--listen 127.0.0.1:0 --port-file port",
      dir, "learner.log");
  // An assertion that fails below must not leave the learner running.
  struct KillOnExit {
    ~KillOnExit() {
      for (int pid : pids) {
        if (kill(pid, SIGKILL) == 0) testing::WaitFor(pid);
      }
    }
    std::vector<int> pids;
  } running{{learner}};
  const int port = WaitForPortFile(dir + "/port");
  ASSERT_GT(port, 0);
  const std::string address = absl::StrCat("127.0.0.1:", port);
  const std::shared_ptr<const LoadedTask> task = *LoadedTask::Load("hopper");
  auto stub = proto::Learner::NewStub(rpc::MakeChannel(address, {}));
  grpc::ClientContext context;
  context.set_deadline(rpc::Deadline(absl::Seconds(150)));
  proto::SubscribeRequest request;
  request.set_actor_id(7);
  request.set_env_id("hopper");
  request.set_spec_hash(task->spec_hash());
  auto reader = stub->Subscribe(&context, request);
  proto::PolicyUpdate update;  // The version with grant 0, then its grant.
  for (int i = 0; i < 4 && update.grant_steps() == 0; ++i) {
    ASSERT_TRUE(reader->Read(&update));
  }
  ASSERT_EQ(update.grant_steps(), 500) << "the first batch is all its own";
  const int actor = testing::StartProgram(
      "shrinkrl-actor", absl::StrCat("--env hopper --learner ", address), dir,
      "actor.log");
  running.pids.push_back(actor);
  const std::string metrics = dir + "/runs/s/metrics.csv";
  EXPECT_TRUE(WaitUntil([&] { return ReadCsv(metrics).size() >= 3; }, 60))
      << ReadTextFile(dir + "/learner.log") << ReadTextFile(dir + "/actor.log");
  kill(learner, SIGTERM);
  EXPECT_EQ(testing::WaitFor(learner), 0);
  kill(actor, SIGTERM);
  testing::WaitFor(actor);
  running.pids.clear();
  context.TryCancel();
  while (reader->Read(&update)) {
  }
  reader->Finish().IgnoreError();
  const std::string log = ReadTextFile(dir + "/learner.log");
  EXPECT_THAT(log, HasSubstr("took back actor 7's grant of 500 steps"));
  // Subscribed all along: it leaves only when the learner stops.
  EXPECT_GT(log.find("actor 7 left"), log.find("iter 2 ")) << log;
}

// Issue 10, "faults survived": kill -9 of a model server started by hand.
// The learner trains on with PPO (fallbacks in metrics.csv), no call
// waiting longer than --model-server-wait; a model server started again on
// the same port and --state-dir restores its newest snapshot, and PPO-MBS
// resumes.
TEST(DistributedRunTest, LearnerOutlivesAKilledModelServerAndResumesMbs) {
  const std::string dir = testing::MakeTempDir("model_outage");
  const std::string server_args = "--env hopper --state-dir state --listen ";
  int server = testing::StartProgram(
      "shrinkrl-model-server",
      server_args + "127.0.0.1:0 --port-file model_port", dir, "model1.log");
  const int model_port = WaitForPortFile(dir + "/model_port");
  ASSERT_GT(model_port, 0);
  const int learner = testing::StartProgram(
      "shrinkrl-learner",
      absl::StrCat("--env hopper --algo ppo-mbs --steps 1000000 "
                   "--batch-steps 500 --inner-iters 2 --eval-steps 0 "
                   "--actors 1 --mbs-imagined-steps 2000 --mbs-horizon 10 "
                   "--model-server-wait 2 --name m --listen 127.0.0.1:0 "
                   "--port-file port --model-server 127.0.0.1:",
                   model_port),
      dir, "learner.log");
  const int port = WaitForPortFile(dir + "/port");
  ASSERT_GT(port, 0);
  const int actor = testing::StartProgram(
      "shrinkrl-actor",
      absl::StrCat("--env hopper --actor-id 0 --learner 127.0.0.1:", port), dir,
      "actor.log");
  const std::string metrics = dir + "/runs/m/metrics.csv";
  const auto mbs_rows_after = [&](size_t first) {
    const Rows rows = ReadCsv(metrics);
    size_t n = 0;
    for (size_t i = first; i < rows.size(); ++i)
      n += rows[i].at("fallback") == "0";
    return n;
  };
  ASSERT_TRUE(WaitUntil([&] { return mbs_rows_after(0) >= 2; }, 180))
      << ReadTextFile(dir + "/learner.log");
  ASSERT_EQ(kill(server, SIGKILL), 0);
  testing::WaitFor(server);
  const size_t at_kill = ReadCsv(metrics).size();
  // Training goes on without the model server.
  ASSERT_TRUE(
      WaitUntil([&] { return ReadCsv(metrics).size() >= at_kill + 3; }, 120))
      << ReadTextFile(dir + "/learner.log");
  server = testing::StartProgram(
      "shrinkrl-model-server",
      server_args + absl::StrCat("127.0.0.1:", model_port), dir, "model2.log");
  const size_t at_restart = ReadCsv(metrics).size();
  EXPECT_TRUE(WaitUntil([&] { return mbs_rows_after(at_restart) >= 2; }, 120))
      << ReadTextFile(dir + "/learner.log");
  const Rows rows = ReadCsv(metrics);
  for (size_t i = at_kill + 1; i < at_restart && i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].at("fallback"), "1") << "iteration " << i;
  }
  const std::string log = ReadTextFile(dir + "/learner.log");
  EXPECT_THAT(log, HasSubstr("the model server does not answer"));
  EXPECT_THAT(log, HasSubstr("the model server answers again"));
  EXPECT_THAT(ReadTextFile(dir + "/model2.log"), HasSubstr("restored model-"));
  for (const int pid : {learner, actor, server}) kill(pid, SIGTERM);
  EXPECT_EQ(testing::WaitFor(learner), 0);
  testing::WaitFor(actor);
  EXPECT_EQ(testing::WaitFor(server), 0);
}

TEST(DistributedRunTest, HealthCheckAnswersServingThenFailsWhenGone) {
  const std::string dir = testing::MakeTempDir("health");
  const int server = testing::StartProgram(
      "shrinkrl-model-server",
      "--env hopper --listen 127.0.0.1:0 --port-file port --state-dir state",
      dir, "server.log");
  const int port = WaitForPortFile(dir + "/port");
  ASSERT_GT(port, 0);
  const std::string address = absl::StrCat("127.0.0.1:", port);
  const testing::RunResult up = RunShrinkrl("health " + address);
  EXPECT_EQ(up.exit_code, 0) << up.err;
  EXPECT_THAT(up.out, HasSubstr("SERVING"));
  kill(server, SIGTERM);
  EXPECT_EQ(testing::WaitFor(server), 0);
  const testing::RunResult down =
      RunShrinkrl("health " + address + " --timeout 1");
  EXPECT_EQ(down.exit_code, 1);
  EXPECT_THAT(down.err, HasSubstr(address));
  EXPECT_EQ(RunShrinkrl("health localhost").exit_code, 2);
}

// Issue 13: `shrinkrl train --metrics-port-base P` gives the learner
// --metrics-listen 127.0.0.1:P, the model server P + 1 and actor i P + 2 + i
// (and passes the flag itself to no child).
TEST(LauncherMetricsTest, MetricsPortBaseGivesEveryProcessAnEndpoint) {
  const int base = testing::FreeLoopbackPorts(4);  // kSmall: 2 actors.
  ASSERT_GT(base, 0);
  const std::string dir = testing::MakeTempDir("distributed_metrics");
  const int pid = testing::StartShrinkrl(
      absl::StrCat("train ", kSmall,
                   " --algo ppo-mbs --steps 1000000 --name m "
                   "--metrics-port-base ",
                   base),
      dir, "launcher.log");
  ASSERT_GT(pid, 0);
  const std::pair<int, std::string> endpoints[] = {{base, "learner"},
                                                   {base + 1, "model-server"},
                                                   {base + 2, "actor"},
                                                   {base + 3, "actor"}};
  for (const auto& [port, role] : endpoints) {
    const std::string info =
        absl::StrCat("shrinkrl_build_info{role=\"", role, "\"");
    EXPECT_TRUE(WaitUntil(
        [&, port = port] {
          return absl::StrContains(
              testing::HttpBody(testing::HttpGet(port, "/metrics")), info);
        },
        120))
        << role << " on port " << port << "\n"
        << ReadTextFile(dir + "/launcher.log");
  }
  // The learner's endpoint shows the run once an iteration is done.
  EXPECT_TRUE(WaitUntil(
      [&] {
        return absl::StrContains(
            testing::HttpBody(testing::HttpGet(base, "/metrics")),
            "\nshrinkrl_learner_iteration ");
      },
      120));
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  EXPECT_EQ(testing::WaitFor(pid), 130);
}

}  // namespace
}  // namespace shrinkrl
