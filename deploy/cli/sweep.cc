// `shrinkrl sweep --plan FILE`: runs the plan's `shrinkrl train` runs as
// child processes, up to --jobs at once; a finished run is skipped, a killed
// one resumed, and every run gets one row in <out>/sweep.csv (appended,
// kept across sweeps). SIGINT/SIGTERM is passed on to the running children,
// which the sweep waits for. Single-threaded: one loop starts, reaps and
// stops the children.
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "common/file_util.h"
#include "common/rpc/rpc.h"
#include "common/status_macros.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/launch.h"
#include "deploy/cli/train_flags.h"
#include "learner/run_dir.h"
#include "learner/training_loop.h"

namespace shrinkrl::cli {
namespace {

// Flags the sweep sets itself on every run.
constexpr const char* kSweepFlags[] = {
    "--name", "--out", "--resume", "--resume-if-exists", "--help", "-h"};

// How long stopped children get before SIGKILL: the train launcher gives
// its own children 20 s.
constexpr absl::Duration kStopGrace = absl::Seconds(60);

// One line of the plan.
struct PlannedRun {
  int line = 0;
  std::string name;
  std::vector<std::string> args;  // After `train`, with --name and --out.
  TrainConfig config;             // Resolved: run directory, step budget.
};

bool IsRunName(const std::string& name) {
  if (name.empty() || name[0] == '.' || name[0] == '-') return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return absl::ascii_isalnum(c) || c == '.' || c == '_' || c == '-';
  });
}

// A plan line without its comment, as NAME and `shrinkrl train` flags
// (checked with the train command's own parser and resolution).
absl::StatusOr<PlannedRun> ParsePlanLine(const std::vector<std::string>& words,
                                         const std::string& out) {
  PlannedRun run;
  run.name = words[0];
  if (!IsRunName(run.name)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "expected NAME then `shrinkrl train` flags; '", run.name,
        "' is not a run name (letters, digits, '.', '_' and '-', not "
        "starting with '.' or '-')"));
  }
  for (size_t i = 1; i < words.size(); ++i) {
    for (const char* flag : kSweepFlags) {
      if (words[i] == flag || words[i].starts_with(absl::StrCat(flag, "="))) {
        return absl::InvalidArgumentError(absl::StrCat(
            words[i],
            " is the sweep's to set (the run is named by the line's first "
            "word, written under --out, resumed when killed)"));
      }
    }
    run.args.push_back(words[i]);
  }
  run.args.insert(run.args.end(), {"--name", run.name, "--out", out});
  TrainCommandFlags flags;
  CLI::App parser("shrinkrl train");
  AddTrainCommandFlags(&parser, &flags);
  std::vector<std::string> reversed(run.args.rbegin(), run.args.rend());
  try {
    parser.parse(reversed);
  } catch (const CLI::ParseError& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("not a `shrinkrl train` flag list: ", e.what()));
  }
  ASSIGN_OR_RETURN(run.config, ResolveTrainFlags(flags.train));
  return run;
}

// Every run of the plan file at `path`, or one error listing each bad line
// as PATH:LINE: what is wrong.
absl::StatusOr<std::vector<PlannedRun>> ReadPlan(const std::string& path,
                                                 const std::string& out) {
  ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  std::vector<PlannedRun> runs;
  std::vector<std::string> errors;
  std::map<std::string, int> lines_of;  // Run name -> its line.
  const std::vector<std::string> lines = absl::StrSplit(text, '\n');
  for (size_t i = 0; i < lines.size(); ++i) {
    const int number = static_cast<int>(i) + 1;
    const std::string line = lines[i].substr(0, lines[i].find('#'));
    const std::vector<std::string> words =
        absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
    if (words.empty()) continue;
    absl::StatusOr<PlannedRun> run = ParsePlanLine(words, out);
    if (run.ok() && lines_of.contains(run->name)) {
      run = absl::InvalidArgumentError(absl::StrCat(
          "run name '", run->name, "' is used on line ", lines_of[run->name],
          " already (each run needs its own directory)"));
    }
    if (!run.ok()) {
      errors.push_back(
          absl::StrCat(path, ":", number, ": ", run.status().message()));
      continue;
    }
    run->line = number;
    lines_of[run->name] = number;
    runs.push_back(*std::move(run));
  }
  if (!errors.empty()) {
    return absl::InvalidArgumentError(absl::StrJoin(errors, "\n"));
  }
  if (runs.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        path,
        ": no runs (expected lines of NAME then `shrinkrl train` flags)"));
  }
  return runs;
}

// What the sweep does with a run, and why.
struct Plan {
  enum Action { kFresh, kResume, kSkip, kRefuse } action;
  std::string why;
};

const char* ActionName(Plan::Action action) {
  switch (action) {
    case Plan::kFresh:
      return "fresh";
    case Plan::kResume:
      return "resume";
    case Plan::kSkip:
      return "skip";
    case Plan::kRefuse:
      return "refuse";
  }
  return "";
}

// Finished means a checkpoint at the step budget: the run's last iteration
// writes one after its metrics and evaluation, so a killed run never looks
// finished. A finished run of other flags than its line's is refused, not
// skipped: the line's experiment was never run.
Plan Inspect(const TrainConfig& config) {
  const std::string dir = RunDirectory(config);
  std::error_code ec;
  if (!std::filesystem::exists(dir + "/config.json", ec)) {
    return {Plan::kFresh, "new"};
  }
  const absl::StatusOr<int64_t> steps = CheckpointedSteps(dir);
  if (!steps.ok()) {
    return {Plan::kFresh, "no readable checkpoint: moved aside, started again"};
  }
  const std::string at = absl::StrCat(*steps, " of ", config.steps(), " steps");
  if (*steps >= config.steps()) {
    const absl::StatusOr<std::string> stored = ReadFile(dir + "/config.json");
    const absl::Status same =
        stored.ok() ? CheckSameConfig(*stored, config) : stored.status();
    if (!same.ok()) {
      return {Plan::kRefuse,
              absl::StrCat("finished with other flags: ",
                           absl::StripPrefix(same.message(), "--resume: "),
                           "; rename the line's run or move '", dir, "' away")};
    }
    return {Plan::kSkip, "finished: " + at};
  }
  return {Plan::kResume, "checkpoint at " + at};
}

// A started run.
struct Running {
  const PlannedRun* run;
  Plan::Action action;
  pid_t pid;
  absl::Time start;
  std::string log;
  int max_running = 1;  // Runs at once during its life, itself included.
};

// The last non-empty line of `path` ("" when none), for a failure message.
std::string LastLine(const std::string& path) {
  const absl::StatusOr<std::string> text = ReadFile(path);
  if (!text.ok()) return "";
  const std::vector<std::string> lines =
      absl::StrSplit(*text, '\n', absl::SkipWhitespace());
  return lines.empty() ? "" : std::string(lines.back());
}

std::string UtcTime(absl::Time t) {
  return absl::FormatTime("%Y-%m-%dT%H:%M:%SZ", t, absl::UTCTimeZone());
}

class Sweep {
 public:
  static absl::StatusOr<std::unique_ptr<Sweep>> Create(const std::string& out,
                                                       int jobs) {
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) {
      return absl::InternalError(
          absl::StrCat("cannot create --out '", out, "': ", ec.message()));
    }
    const std::string csv_path = out + "/sweep.csv";
    ASSIGN_OR_RETURN(
        std::unique_ptr<CsvWriter> csv,
        CsvWriter::Open(csv_path,
                        {"name", "action", "result", "exit_code", "started_utc",
                         "wall_s", "cpu_s", "max_running"}));
    // Two sweeps on one directory would start the same runs twice. The
    // runs inherit the lock (no O_CLOEXEC): it holds until the last process
    // of this sweep exits, even when the sweep itself was killed first.
    const int lock = open(csv_path.c_str(), O_RDONLY);
    if (lock < 0 || flock(lock, LOCK_EX | LOCK_NB) != 0) {
      if (lock >= 0) close(lock);
      return absl::FailedPreconditionError(absl::StrCat(
          "another sweep, or a run it started, is still running on '", out,
          "' (", csv_path, " is locked)"));
    }
    return std::unique_ptr<Sweep>(new Sweep(out, jobs, std::move(csv), lock));
  }
  ~Sweep() { close(lock_fd_); }

  // Runs `runs` in order; the exit code (kExitFailure when a run failed,
  // 130 when stopped).
  int Run(const std::vector<PlannedRun>& runs) {
    rpc::InstallStopHandler();
    const absl::Time start = absl::Now();
    size_t next = 0;
    absl::Time kill_at = absl::InfiniteFuture();
    for (;;) {
      if (rpc::StopRequested() && kill_at == absl::InfiniteFuture()) {
        kill_at = absl::Now() + kStopGrace;
        Note(absl::StrCat("stopping ", running_.size(),
                          " run(s); start the sweep again to resume them"));
        for (const Running& r : running_) kill(r.pid, SIGTERM);
      }
      if (absl::Now() > kill_at) {
        for (const Running& r : running_) kill(r.pid, SIGKILL);
      }
      while (!rpc::StopRequested() &&
             running_.size() < static_cast<size_t>(jobs_) &&
             next < runs.size()) {
        Start(runs[next++]);
      }
      if (running_.empty() && (rpc::StopRequested() || next == runs.size())) {
        break;
      }
      if (!ReapOne()) absl::SleepFor(absl::Milliseconds(100));
    }
    Note(absl::StrCat(counts_["ok"] + counts_["failed"] + counts_["stopped"],
                      " run(s) ended (", counts_["ok"], " ok, ",
                      counts_["failed"], " failed, ", counts_["stopped"],
                      " stopped), ", counts_["skipped"], " skipped, ",
                      runs.size() - next, " not started; wall ",
                      absl::FormatDuration(
                          absl::Trunc(absl::Now() - start, absl::Seconds(1))),
                      "; one row each in ", out_, "/sweep.csv"));
    if (counts_["failed"] > 0) return kExitFailure;
    return rpc::StopRequested() ? 130 : kExitOk;
  }

 private:
  Sweep(std::string out, int jobs, std::unique_ptr<CsvWriter> csv, int lock)
      : out_(std::move(out)),
        jobs_(jobs),
        csv_(std::move(csv)),
        lock_fd_(lock) {}

  static void Note(const std::string& line) {
    std::printf("shrinkrl sweep: %s\n", line.c_str());
    std::fflush(stdout);
  }

  void Record(const std::string& name, Plan::Action action,
              const std::string& result, const std::vector<std::string>& rest) {
    ++counts_[result];
    std::vector<std::string> row = {name, ActionName(action), result};
    row.insert(row.end(), rest.begin(), rest.end());
    if (absl::Status s = csv_->Append(row); !s.ok()) {
      Note(absl::StrCat("warning: ", s.message()));
    }
  }

  void Start(const PlannedRun& run) {
    const Plan plan = Inspect(run.config);
    if (plan.action == Plan::kSkip || plan.action == Plan::kRefuse) {
      const bool skip = plan.action == Plan::kSkip;
      Note(absl::StrCat(ActionName(plan.action), " ", run.name, " (", plan.why,
                        ")"));
      Record(run.name, plan.action, skip ? "skipped" : "failed",
             {"", UtcTime(absl::Now()), "", "", ""});
      return;
    }
    const absl::Time now = absl::Now();
    const auto fail = [&](const absl::Status& s) {
      Note(absl::StrCat(run.name, " failed to start: ", s.message()));
      Record(run.name, plan.action, "failed", {"", UtcTime(now), "", "", ""});
    };
    // Resumes a run with a checkpoint; moves one without one aside.
    TrainConfig config = run.config;
    if (absl::Status s = ResolveResumeIfExists(&config, "shrinkrl sweep");
        !s.ok()) {
      return fail(s);
    }
    const Plan::Action action = config.resume() ? Plan::kResume : Plan::kFresh;
    const std::string dir = RunDirectory(config);
    std::error_code ec;
    std::filesystem::create_directories(dir + "/logs", ec);
    const std::string log = dir + "/logs/train.log";
    std::vector<std::string> argv = {BinaryDir() + "/shrinkrl", "train"};
    argv.insert(argv.end(), run.args.begin(), run.args.end());
    if (config.resume()) argv.push_back("--resume");
    const int fd =
        open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0) {
      return fail(absl::InternalError(absl::StrCat(
          "cannot open '", log, "' for appending: ", std::strerror(errno))));
    }
    const std::string header =
        absl::StrCat("=== shrinkrl sweep ", UtcTime(now), ": ",
                     absl::StrJoin(argv, " "), "\n");
    if (write(fd, header.data(), header.size()) < 0) {
      // The log is best effort; the run's own files are what counts.
    }
    const absl::StatusOr<pid_t> pid = SpawnProcess(argv, fd, fd);
    close(fd);
    if (!pid.ok()) return fail(pid.status());
    running_.push_back({.run = &run,
                        .action = action,
                        .pid = *pid,
                        .start = now,
                        .log = log,
                        .max_running = 1});
    const int at_once = static_cast<int>(running_.size());
    for (Running& r : running_)
      r.max_running = std::max(r.max_running, at_once);
    Note(absl::StrCat("start ", run.name, " (", ActionName(action), ": ",
                      action == Plan::kResume ? plan.why : "new", "; pid ",
                      *pid, "; ", at_once, " running; log ", log, ")"));
  }

  // Reaps one exited run and records it; false when none had exited.
  bool ReapOne() {
    int status = 0;
    rusage usage = {};
    const pid_t pid = wait4(-1, &status, WNOHANG, &usage);
    if (pid <= 0) return false;
    const auto it =
        std::find_if(running_.begin(), running_.end(),
                     [&](const Running& r) { return r.pid == pid; });
    if (it == running_.end()) return true;
    const Running r = *it;
    running_.erase(it);
    const absl::Duration wall = absl::Now() - r.start;
    const double cpu_s =
        usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
        (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec) * 1e-6;
    const int code =
        WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    const std::string result = code == 0              ? "ok"
                               : rpc::StopRequested() ? "stopped"
                                                      : "failed";
    std::string line = absl::StrCat(
        r.run->name, " ", result, " after ",
        absl::FormatDuration(absl::Trunc(wall, absl::Seconds(1))), " (exit ",
        code, r.max_running > 1 ? ", shared the machine" : "", ")");
    if (result == "failed") {
      absl::StrAppend(&line, ": ", LastLine(r.log), "; see ", r.log);
    }
    Note(line);
    Record(r.run->name, r.action, result,
           {absl::StrCat(code), UtcTime(r.start),
            CsvNumber(absl::ToDoubleSeconds(wall)), CsvNumber(cpu_s),
            absl::StrCat(r.max_running)});
    return true;
  }

  const std::string out_;
  const int jobs_;
  std::unique_ptr<CsvWriter> csv_;
  const int lock_fd_;
  std::vector<Running> running_;
  std::map<std::string, int> counts_;  // Recorded runs by result.
};

}  // namespace

void AddSweepCommand(CLI::App& app, int* exit_code) {
  struct Flags {
    std::string plan;
    std::string out = "runs";
    int jobs = 1;
    bool dry_run = false;
  };
  auto flags = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "sweep",
      "Run a plan of `shrinkrl train` runs, --jobs at once: a finished run "
      "is skipped, a killed one resumed; one row per run (wall and CPU "
      "seconds, exit code, runs at once) is appended to <out>/sweep.csv. "
      "Plan lines: NAME then train flags (# comments, blank lines skipped); "
      "run NAME becomes <out>/NAME, its output <out>/NAME/logs/train.log");
  cmd->add_option("--plan", flags->plan, "The plan file")->required();
  cmd->add_option("--out", flags->out,
                  "Parent folder of the run directories and sweep.csv")
      ->capture_default_str();
  cmd->add_option("--jobs", flags->jobs,
                  "Runs at once (their rows say when runs shared the machine)")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_flag("--dry-run", flags->dry_run,
                "Print what each run would do (fresh, resume, skip) and its "
                "command; start nothing");
  cmd->callback([flags, exit_code] {
    auto fail = [&](const absl::Status& s) {
      std::fprintf(stderr, "shrinkrl sweep: %s\n",
                   std::string(s.message()).c_str());
      *exit_code = ExitCodeFor(s);
    };
    const absl::StatusOr<std::vector<PlannedRun>> runs =
        ReadPlan(flags->plan, flags->out);
    if (!runs.ok()) return fail(runs.status());
    if (flags->dry_run) {
      for (const PlannedRun& run : *runs) {
        const Plan plan = Inspect(run.config);
        std::printf("%s: %s (%s): shrinkrl train %s\n", run.name.c_str(),
                    ActionName(plan.action), plan.why.c_str(),
                    absl::StrJoin(run.args, " ").c_str());
      }
      *exit_code = kExitOk;
      return;
    }
    absl::StatusOr<std::unique_ptr<Sweep>> sweep =
        Sweep::Create(flags->out, flags->jobs);
    if (!sweep.ok()) return fail(sweep.status());
    *exit_code = (*sweep)->Run(*runs);
  });
}

}  // namespace shrinkrl::cli
