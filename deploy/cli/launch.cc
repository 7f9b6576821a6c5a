#include "deploy/cli/launch.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "common/file_util.h"
#include "common/rpc/rpc.h"
#include "common/rpc/security.h"
#include "common/status_macros.h"
#include "deploy/cli/process_flags.h"
#include "learner/run_dir.h"
#include "learner/training_loop.h"

namespace shrinkrl::cli {
namespace {

// A dead actor or model server is started again, at most this many times
// within kRestartWindow; the learner is never restarted (the run is its).
constexpr int kMaxRestarts = 5;
constexpr absl::Duration kRestartWindow = absl::Minutes(10);

struct Child {
  std::string name;               // "learner", "model-server", "actor-0", ...
  std::string binary;             // shrinkrl-<binary>.
  std::vector<std::string> args;  // Its flags, to start it again.
  pid_t pid = -1;
  std::optional<int> exit_code;  // Once reaped (128 + signal if killed).
  std::vector<absl::Time> restarts;
  int64_t peak_rss_kib = 0;  // Its largest resident set, over every start.
};

std::string DescribeExit(int code) {
  return code > 128 ? absl::StrCat("code ", code, " (signal ", code - 128, ")")
                    : absl::StrCat("code ", code);
}

class Launcher {
 public:
  explicit Launcher(std::string dir) : dir_(std::move(dir)) {}
  ~Launcher() { StopAll(); }

  // Starts shrinkrl-<binary> as `name`.
  absl::Status Start(const std::string& name, const std::string& binary,
                     std::vector<std::string> args, bool pipe_stdout) {
    ASSIGN_OR_RETURN(const pid_t pid, Spawn(name, binary, args, pipe_stdout));
    children_.push_back({.name = name,
                         .binary = binary,
                         .args = std::move(args),
                         .pid = pid,
                         .exit_code = std::nullopt,
                         .restarts = {}});
    return absl::OkStatus();
  }

  // Starts the exited child `name` again, with `args` when given; fails once
  // it was restarted kMaxRestarts times within kRestartWindow.
  absl::Status Restart(const std::string& name,
                       std::optional<std::vector<std::string>> args = {}) {
    Child* c = Find(name);
    const absl::Time now = absl::Now();
    std::erase_if(c->restarts,
                  [&](absl::Time t) { return now - t > kRestartWindow; });
    if (c->restarts.size() >= kMaxRestarts) {
      return absl::UnavailableError(absl::StrCat(
          name, " exited with ", DescribeExit(*c->exit_code), " after ",
          kMaxRestarts, " restarts within ",
          absl::FormatDuration(kRestartWindow), "; see ", dir_, "/logs/", name,
          ".log (the run continues with --resume)"));
    }
    c->restarts.push_back(now);
    if (args) c->args = *std::move(args);
    const std::string why = absl::StrCat(
        name, " exited with ", DescribeExit(*c->exit_code), "; restarting it (",
        c->restarts.size(), " of at most ", kMaxRestarts, " within ",
        absl::FormatDuration(kRestartWindow), ")");
    Note(why);
    AppendToLog(name, absl::StrCat("=== shrinkrl train: ", why, "\n"));
    ASSIGN_OR_RETURN(c->pid, Spawn(name, c->binary, c->args, false));
    c->exit_code.reset();
    return absl::OkStatus();
  }

  Child* Find(const std::string& name) {
    for (Child& c : children_) {
      if (c.name == name) return &c;
    }
    return nullptr;
  }

  // A launcher line, kept apart from the learner's updating progress line.
  void Note(const std::string& line) { ShowLine("shrinkrl train: " + line); }

  // Reaps children that exited; returns the first one not yet reported.
  const Child* Reap() {
    for (Child& c : children_) {
      if (ReapOne(c)) return &c;
    }
    return nullptr;
  }

  // Waits for a port file the child `name` writes; fails if it exits.
  absl::StatusOr<int> WaitForPort(const std::string& name,
                                  const std::string& path) {
    const absl::Time until = absl::Now() + absl::Seconds(120);
    while (absl::Now() < until) {
      if (rpc::StopRequested()) return absl::CancelledError("stop requested");
      absl::StatusOr<std::string> text = ReadFile(path);
      int port = 0;
      if (text.ok() &&
          absl::SimpleAtoi(absl::StripAsciiWhitespace(*text), &port) &&
          port > 0) {
        return port;
      }
      // Only `name`: another child's exit is the caller's to handle later.
      if (Child* c = Find(name); ReapOne(*c)) {
        return absl::UnavailableError(absl::StrCat(
            name, " exited with ", DescribeExit(*c->exit_code),
            " before listening; see ", dir_, "/logs/", name, ".log"));
      }
      absl::SleepFor(absl::Milliseconds(50));
    }
    return absl::DeadlineExceededError(
        absl::StrCat(name, " did not listen within 120 s; see ", dir_, "/logs/",
                     name, ".log"));
  }

  // Shows the learner's progress; false once its stdout closed.
  bool PumpProgress(absl::Duration wait) {
    if (progress_fd_ < 0) return false;
    pollfd p{.fd = progress_fd_, .events = POLLIN, .revents = 0};
    if (poll(&p, 1, static_cast<int>(absl::ToInt64Milliseconds(wait))) <= 0) {
      return true;
    }
    char buffer[4096];
    const ssize_t n = read(progress_fd_, buffer, sizeof(buffer));
    if (n <= 0) {
      if (!pending_.empty()) ShowLine(pending_);
      pending_.clear();
      close(progress_fd_);
      progress_fd_ = -1;
      if (tty_ && updating_) std::fputc('\n', stdout);
      return false;
    }
    if (write(progress_log_fd_, buffer, n) < 0) {
      // The log is best effort; the screen still shows progress.
    }
    pending_.append(buffer, n);
    size_t newline;
    while ((newline = pending_.find('\n')) != std::string::npos) {
      ShowLine(pending_.substr(0, newline));
      pending_.erase(0, newline + 1);
    }
    return true;
  }

  // SIGTERM to every child still running, SIGKILL after `grace`.
  void StopAll(absl::Duration grace = absl::Seconds(20)) {
    for (const Child& c : children_) {
      if (!c.exit_code) kill(c.pid, SIGTERM);
    }
    const absl::Time until = absl::Now() + grace;
    while (Running() && absl::Now() < until) {
      PumpProgress(absl::Milliseconds(50));
      Reap();
    }
    for (Child& c : children_) {
      if (c.exit_code) continue;
      std::fprintf(stderr, "shrinkrl train: %s did not stop; killing it\n",
                   c.name.c_str());
      kill(c.pid, SIGKILL);
      Wait(c, 0);
    }
    if (progress_log_fd_ >= 0) close(progress_log_fd_);
    progress_log_fd_ = -1;
  }

  bool Running() const {
    for (const Child& c : children_) {
      if (!c.exit_code) return true;
    }
    return false;
  }

  const std::vector<Child>& children() const { return children_; }

  // "peak RSS: learner 95 MiB, model-server 205 MiB, ..." of the reaped
  // children (kernel figures from wait4, over every restart).
  std::string PeakMemory() const {
    std::vector<std::string> parts;
    for (const Child& c : children_) {
      parts.push_back(
          absl::StrCat(c.name, " ", (c.peak_rss_kib + 512) / 1024, " MiB"));
    }
    return absl::StrCat("peak RSS: ", absl::StrJoin(parts, ", "));
  }

 private:
  // Whether `c` exited just now (its exit code is then set).
  bool ReapOne(Child& c) { return !c.exit_code && Wait(c, WNOHANG); }

  // wait4 for `c` with `options`: true when it was reaped, with its exit
  // code and peak resident set recorded.
  static bool Wait(Child& c, int options) {
    int status = 0;
    rusage usage = {};
    if (wait4(c.pid, &status, options, &usage) != c.pid) return false;
    c.exit_code =
        WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    c.peak_rss_kib = std::max<int64_t>(c.peak_rss_kib, usage.ru_maxrss);
    return true;
  }

  std::string LogPath(const std::string& name) const {
    return absl::StrCat(dir_, "/logs/", name, ".log");
  }

  void AppendToLog(const std::string& name, const std::string& text) const {
    const int fd = open(LogPath(name).c_str(),
                        O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0) return;  // The log is best effort.
    if (write(fd, text.data(), text.size()) < 0) {
    }
    close(fd);
  }

  // Starts shrinkrl-<binary> with its log (and, with `pipe_stdout`, its
  // stdout piped to the progress display).
  absl::StatusOr<pid_t> Spawn(const std::string& name,
                              const std::string& binary,
                              std::vector<std::string> argv, bool pipe_stdout) {
    const std::string log = LogPath(name);
    const int log_fd =
        open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (log_fd < 0) {
      return absl::InternalError(absl::StrCat("cannot open '", log, "'"));
    }
    int out_fd = log_fd;
    int pipe_fds[2] = {-1, -1};
    if (pipe_stdout) {
      if (pipe2(pipe_fds, O_CLOEXEC) != 0) {
        close(log_fd);
        return absl::InternalError("pipe failed");
      }
      out_fd = pipe_fds[1];
    }
    argv.insert(argv.begin(), absl::StrCat(BinaryDir(), "/shrinkrl-", binary));
    absl::StatusOr<pid_t> pid = SpawnProcess(argv, out_fd, log_fd);
    if (pipe_stdout) close(pipe_fds[1]);
    if (!pid.ok()) {
      close(log_fd);
      return pid.status();
    }
    if (pipe_stdout) {
      progress_fd_ = pipe_fds[0];
      progress_log_fd_ = log_fd;
    } else {
      close(log_fd);
    }
    return *pid;
  }

  // Iteration lines rewrite one line on a terminal; others stay.
  void ShowLine(const std::string& line) {
    if (!tty_) {
      std::printf("%s\n", line.c_str());
    } else if (line.starts_with("iter ")) {
      std::printf("\r\033[K%s", line.c_str());
      updating_ = true;
    } else {
      std::printf("%s%s\n", updating_ ? "\r\033[K" : "", line.c_str());
      updating_ = false;
    }
    std::fflush(stdout);
  }

  const std::string dir_;
  const bool tty_ = isatty(1) != 0;
  bool updating_ = false;
  std::vector<Child> children_;
  int progress_fd_ = -1;
  int progress_log_fd_ = -1;
  std::string pending_;
};

}  // namespace

std::string BinaryDir() {
  std::error_code ec;
  return std::filesystem::read_symlink("/proc/self/exe", ec)
      .parent_path()
      .string();
}

absl::StatusOr<pid_t> SpawnProcess(const std::vector<std::string>& argv,
                                   int stdout_fd, int log_fd) {
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    return absl::InternalError(absl::StrCat("fork: ", std::strerror(errno)));
  }
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(1);  // The parent died meanwhile.
    const int null = open("/dev/null", O_RDONLY);
    dup2(null, 0);
    dup2(stdout_fd, 1);
    dup2(log_fd, 2);
    std::vector<char*> args;
    for (const std::string& a : argv)
      args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    std::fprintf(stderr, "cannot run %s: %s\n", args[0], std::strerror(errno));
    _exit(127);
  }
  return pid;
}

namespace {

// Until the learner exits (done), a child fails, or a stop is requested:
// restarts a failed actor or model server (the latter on its old port,
// which the learner knows), stops everything at the end.
absl::Status Supervise(Launcher& launcher, const std::string& dir,
                       int model_server_port) {
  std::error_code ec;
  for (;;) {
    launcher.PumpProgress(absl::Milliseconds(200));
    if (rpc::StopRequested()) {
      launcher.StopAll();
      return absl::CancelledError(absl::StrCat(
          "stopped; continue the run with the same flags and --resume"));
    }
    const Child* c = launcher.Reap();
    if (c == nullptr) continue;
    if (c->name == "learner") {
      while (launcher.PumpProgress(absl::Milliseconds(100))) {
      }
      const int code = *c->exit_code;
      launcher.StopAll(absl::Seconds(10));
      launcher.Note(launcher.PeakMemory());
      if (code != 0) {
        return absl::InternalError(absl::StrCat("the learner exited with code ",
                                                code, "; see ", dir,
                                                "/logs/learner.log"));
      }
      return absl::OkStatus();
    }
    // An actor that exits 0 was told the run is over.
    if (c->name != "model-server" && *c->exit_code == 0) continue;
    const std::string name = c->name;
    absl::Status restarted;
    if (name == "model-server") {
      // On its old port, which the learner knows; with its --state-dir.
      const std::string port_file = dir + "/logs/model-server.port";
      std::filesystem::remove(port_file, ec);
      std::vector<std::string> args = launcher.Find(name)->args;
      std::replace(args.begin(), args.end(), std::string("127.0.0.1:0"),
                   absl::StrCat("127.0.0.1:", model_server_port));
      restarted = launcher.Restart(name, std::move(args));
      if (restarted.ok()) {
        restarted = launcher.WaitForPort(name, port_file).status();
      }
    } else {
      restarted = launcher.Restart(name);
    }
    if (!restarted.ok()) {
      launcher.StopAll();
      return restarted;
    }
  }
}

}  // namespace

absl::Status LaunchLocal(const TrainConfig& config,
                         const std::vector<std::string>& train_args,
                         bool secure, int metrics_port_base) {
  const std::string dir = RunDirectory(config);
  if (metrics_port_base > 0 &&
      metrics_port_base + 1 + config.actors() > 65535) {
    return absl::InvalidArgumentError(
        absl::StrCat("--metrics-port-base ", metrics_port_base, ": the ",
                     config.actors(), " actors' ports would pass 65535"));
  }
  // The --metrics-listen address of the process `offset` ports past the
  // base ("": none).
  const auto metrics_listen = [&](int offset) {
    return metrics_port_base > 0
               ? absl::StrCat("127.0.0.1:", metrics_port_base + offset)
               : std::string();
  };
  // The learner prepares the directory; the logs need it first.
  RETURN_IF_ERROR(CheckRunDirectory(dir, config.resume()));
  std::error_code ec;
  std::filesystem::create_directories(dir + "/logs", ec);
  if (ec) {
    return absl::InternalError(
        absl::StrCat("cannot create '", dir, "/logs': ", ec.message()));
  }
  for (const char* f : {"learner.port", "model-server.port"}) {
    std::filesystem::remove(absl::StrCat(dir, "/logs/", f), ec);
  }
  // With `secure`, the files each side of a channel gets.
  rpc::SecurityFiles server_tls, client_tls;
  if (secure) {
    ASSIGN_OR_RETURN(const rpc::SecurityFiles tls,
                     rpc::WriteLoopbackCredentials(dir + "/tls"));
    server_tls = {.tls_cert = tls.tls_cert,
                  .tls_key = tls.tls_key,
                  .tls_ca = "",
                  .tls_client_ca = tls.tls_client_ca,
                  .tls_server_name = "",
                  .auth_token_file = tls.auth_token_file,
                  .refuse_insecure = false};
    client_tls = {.tls_cert = tls.tls_cert,
                  .tls_key = tls.tls_key,
                  .tls_ca = tls.tls_ca,
                  .tls_client_ca = "",
                  .tls_server_name = "",
                  .auth_token_file = tls.auth_token_file,
                  .refuse_insecure = false};
  }
  const std::vector<std::string> server_flags = SecurityArgs(server_tls);
  rpc::InstallStopHandler();
  Launcher launcher(dir);
  std::vector<std::string> learner_args = train_args;
  learner_args.insert(
      learner_args.end(),
      {"--listen", "127.0.0.1:0", "--port-file", dir + "/logs/learner.port"});
  learner_args.insert(learner_args.end(), server_flags.begin(),
                      server_flags.end());
  if (metrics_port_base > 0) {
    learner_args.insert(learner_args.end(),
                        {"--metrics-listen", metrics_listen(0)});
  }
  if (secure) {
    // The learner's certificate and token serve both sides; it adds the CA
    // that the model server's certificate is checked against.
    learner_args.insert(learner_args.end(), {"--tls-ca", dir + "/tls/ca.pem"});
  }
  int model_server_port = 0;
  if (config.algo() == TrainConfig::ppo_mbs) {
    const ModelServerFlags model_server{
        .env = config.env(),
        .task_file = config.task_file(),
        .listen = "127.0.0.1:0",
        .port_file = dir + "/logs/model-server.port",
        .state_dir = dir + "/checkpoints",
        .seed = config.seed(),
        .sync_model = config.sync_model(),
        .dynamics_ensemble = config.dynamics_ensemble(),
        .dynamics_elites = config.dynamics_elites(),
        .dynamics_head = TrainConfig::DynamicsHead_Name(config.dynamics_head()),
        .keep_checkpoint_every = config.keep_checkpoint_every(),
        .security = server_tls,
        .metrics_listen = metrics_listen(1)};
    RETURN_IF_ERROR(launcher.Start("model-server", "model-server",
                                   model_server.ToArgs(), false));
    ASSIGN_OR_RETURN(
        model_server_port,
        launcher.WaitForPort("model-server", dir + "/logs/model-server.port"));
    learner_args.insert(
        learner_args.end(),
        {"--model-server", absl::StrCat("127.0.0.1:", model_server_port)});
  }
  RETURN_IF_ERROR(launcher.Start("learner", "learner", learner_args, true));
  ASSIGN_OR_RETURN(const int learner_port,
                   launcher.WaitForPort("learner", dir + "/logs/learner.port"));
  for (int a = 0; a < config.actors(); ++a) {
    const ActorFlags actor{.env = config.env(),
                           .task_file = config.task_file(),
                           .learner = absl::StrCat("127.0.0.1:", learner_port),
                           .actor_id = a,
                           .envs_per_actor = config.envs_per_actor(),
                           .seed = config.seed(),
                           .reset_noise = config.reset_noise(),
                           .chunk_length = config.chunk_length(),
                           .give_up_after_s = 0.0,
                           .security = client_tls,
                           .metrics_listen = metrics_listen(2 + a)};
    RETURN_IF_ERROR(launcher.Start(absl::StrCat("actor-", a), "actor",
                                   actor.ToArgs(), false));
  }
  std::printf("run %s: learner on 127.0.0.1:%d, %d actor(s); logs in %s/logs\n",
              dir.c_str(), learner_port, config.actors(), dir.c_str());
  if (metrics_port_base > 0) {
    std::printf(
        "metrics: http://127.0.0.1:%d/metrics (learner); model server on "
        "port %d; actor i on port %d + i\n",
        metrics_port_base, metrics_port_base + 1, metrics_port_base + 2);
  }
  std::fflush(stdout);
  return Supervise(launcher, dir, model_server_port);
}

}  // namespace shrinkrl::cli
