#include "common/envs/mujoco_errors.h"

#include <mujoco/mujoco.h>

#include <atomic>
#include <cstdio>
#include <exception>
#include <mutex>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace shrinkrl {
namespace {

// Thrown by the error handler: MuJoCo's contract is that mju_user_error
// never returns, so the only way back is to unwind to CallMujoco (MuJoCo's
// own model compiler handles its errors the same way).
class MujocoErrorException : public std::exception {
 public:
  explicit MujocoErrorException(std::string message)
      : message_(std::move(message)) {}
  const char* what() const noexcept override { return message_.c_str(); }

 private:
  std::string message_;
};

struct Capture {
  std::vector<std::string> warnings;
};

thread_local Capture* tls_capture = nullptr;
std::atomic<MujocoMessageListener> g_listener{nullptr};

void Notify(MujocoMessageKind kind, const char* message) {
  if (MujocoMessageListener listener = g_listener.load()) {
    listener(kind, message);
  }
}

void OnMujocoError(const char* message) {
  Notify(MujocoMessageKind::kError, message);
  if (tls_capture == nullptr) {
    // A MuJoCo call outside CallMujoco is a programmer error; still prefer
    // an exception a caller may catch over MuJoCo's exit().
    std::fprintf(stderr, "MuJoCo error outside CallMujoco: %s\n", message);
  }
  throw MujocoErrorException(message);
}

void OnMujocoWarning(const char* message) {
  Notify(MujocoMessageKind::kWarning, message);
  if (tls_capture != nullptr) {
    tls_capture->warnings.emplace_back(message);
  } else {
    std::fprintf(stderr, "MuJoCo warning: %s\n", message);
  }
}

}  // namespace

void InstallMujocoHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = &OnMujocoError;
    mju_user_warning = &OnMujocoWarning;
  });
}

absl::Status CallMujoco(std::string_view what, absl::FunctionRef<void()> fn) {
  InstallMujocoHandlers();
  Capture capture;
  Capture* const outer = tls_capture;
  tls_capture = &capture;
  std::string error;
  try {
    fn();
  } catch (const MujocoErrorException& e) {
    error = e.what();
  }
  tls_capture = outer;
  if (!error.empty()) {
    return absl::InternalError(
        absl::StrCat(std::string(what), ": MuJoCo error: ", error));
  }
  if (!capture.warnings.empty()) {
    return absl::InternalError(absl::StrCat(
        std::string(what),
        ": MuJoCo warning: ", absl::StrJoin(capture.warnings, "; ")));
  }
  return absl::OkStatus();
}

void SetMujocoMessageListener(MujocoMessageListener listener) {
  InstallMujocoHandlers();
  g_listener.store(listener);
}

}  // namespace shrinkrl
