#include "deploy/render/video_writer.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/file_util.h"

namespace shrinkrl {

absl::StatusOr<std::unique_ptr<VideoWriter>> VideoWriter::Open(
    const std::string& out, int width, int height, double fps) {
  std::vector<std::string> args = {"ffmpeg",
                                   "-nostdin",
                                   "-loglevel",
                                   "error",
                                   "-y",
                                   "-f",
                                   "rawvideo",
                                   "-pix_fmt",
                                   "rgb24",
                                   "-s",
                                   absl::StrCat(width, "x", height),
                                   "-r",
                                   absl::StrFormat("%g", fps),
                                   "-i",
                                   "-"};
  std::unique_ptr<VideoWriter> w(new VideoWriter);
  if (absl::EndsWith(out, ".mp4")) {
    w->out_ = out;
    args.insert(args.end(), {"-c:v", "libx264", "-preset", "veryfast",
                             "-pix_fmt", "yuv420p", out});
  } else if (absl::EndsWith(out, ".gif")) {
    w->out_ = out;
    args.insert(args.end(),
                {"-vf", "split[a][b];[a]palettegen[p];[b][p]paletteuse", out});
  } else if (absl::EndsWith(out, "/")) {
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--out '", out, "': cannot create the folder: ", ec.message()));
    }
    w->out_ = out + "frame-%05d.png";
    args.insert(args.end(), {"-start_number", "0", w->out_});
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("--out '", out,
                     "': expected FILE.mp4, FILE.gif or a folder DIR/ (PNG "
                     "frames)"));
  }
  const std::filesystem::path parent =
      std::filesystem::path(w->out_).parent_path();
  std::error_code ec;
  if (!parent.empty() && !std::filesystem::is_directory(parent, ec)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--out '", out, "': no folder '", parent.string(), "'"));
  }
  w->frame_bytes_ = 3 * static_cast<size_t>(width) * height;
  w->log_ = absl::StrCat(std::filesystem::temp_directory_path().string(),
                         "/shrinkrl-ffmpeg-", getpid(), ".log");
  int fds[2];
  if (pipe(fds) != 0) {
    return absl::InternalError(absl::StrCat("pipe: ", std::strerror(errno)));
  }
  // A write to an ffmpeg that died must be an error, not SIGPIPE.
  signal(SIGPIPE, SIG_IGN);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[0], STDIN_FILENO);
    close(fds[0]);
    close(fds[1]);
    const int log = open(w->log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (log >= 0) dup2(log, STDERR_FILENO);
    execvp("ffmpeg", argv.data());
    _exit(127);
  }
  close(fds[0]);
  if (pid < 0) {
    close(fds[1]);
    return absl::InternalError(absl::StrCat("fork: ", std::strerror(errno)));
  }
  w->pid_ = pid;
  w->pipe_ = fds[1];
  return w;
}

VideoWriter::~VideoWriter() {
  if (pid_ < 0) return;
  close(pipe_);
  kill(pid_, SIGKILL);
  waitpid(pid_, nullptr, 0);
  std::remove(log_.c_str());
}

absl::Status VideoWriter::Write(const std::vector<uint8_t>& rgb) {
  if (rgb.size() != frame_bytes_) {
    return absl::InvalidArgumentError(absl::StrCat(
        "frame of ", rgb.size(), " bytes, expected ", frame_bytes_));
  }
  size_t done = 0;
  while (done < rgb.size()) {
    const ssize_t n = write(pipe_, rgb.data() + done, rgb.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return Close();  // ffmpeg stopped: say why.
    done += static_cast<size_t>(n);
  }
  return absl::OkStatus();
}

absl::Status VideoWriter::Close() {
  if (pid_ < 0) return absl::OkStatus();
  close(pipe_);
  int status = 0;
  waitpid(pid_, &status, 0);
  pid_ = -1;
  const std::string log = ReadFile(log_).value_or("");
  std::remove(log_.c_str());
  if (WIFEXITED(status) && WEXITSTATUS(status) == 127) {
    return absl::UnavailableError(
        "cannot run ffmpeg (Debian's package ffmpeg, which "
        "deploy/install-deps.sh installs)");
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    return absl::InternalError(
        absl::StrCat("ffmpeg failed writing '", out_, "': ", log));
  }
  return absl::OkStatus();
}

}  // namespace shrinkrl
