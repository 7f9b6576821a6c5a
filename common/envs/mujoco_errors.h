// Turns MuJoCo's error and warning callbacks into absl::Status. MuJoCo's
// default error handler calls exit(); once InstallMujocoHandlers() has run,
// an error inside CallMujoco() unwinds back to it and a warning is recorded,
// so the caller gets a status and the process goes on.
// Thread-safe: the handlers are process-wide, the capture is thread_local.
// This header does not include MuJoCo, so test support can use it.
#ifndef SHRINKRL_COMMON_ENVS_MUJOCO_ERRORS_H_
#define SHRINKRL_COMMON_ENVS_MUJOCO_ERRORS_H_

#include <string>
#include <string_view>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"

namespace shrinkrl {

enum class MujocoMessageKind { kWarning, kError };

// Sets mju_user_error / mju_user_warning to shrinkrl's handlers. Idempotent
// and cheap after the first call; every Env and LoadedTask calls it.
void InstallMujocoHandlers();

// Runs `fn` (which calls MuJoCo) on this thread with MuJoCo messages
// captured. Returns INTERNAL naming `what` and MuJoCo's message when MuJoCo
// raised an error (fn is then left at that point: its mjData must be reset
// before further use), or when it raised a warning. Nests: an inner call
// captures only its own messages.
absl::Status CallMujoco(std::string_view what, absl::FunctionRef<void()> fn);

// Observes every MuJoCo message on every thread, before it is captured
// (the test guard in tests/support/mujoco_guard.h). nullptr removes it. The
// listener must be thread-safe.
using MujocoMessageListener = void (*)(MujocoMessageKind kind,
                                       const char* message);
void SetMujocoMessageListener(MujocoMessageListener listener);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_ENVS_MUJOCO_ERRORS_H_
