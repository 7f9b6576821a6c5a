#include "tests/support/mujoco_guard.h"

#include <atomic>

#include "common/envs/mujoco_errors.h"

namespace shrinkrl::testing {
namespace {

std::atomic<int> g_allowed{0};
std::atomic<int> g_messages{0};

void OnMessage(MujocoMessageKind kind, const char* message) {
  g_messages.fetch_add(1);
  if (g_allowed.load() > 0) return;
  ADD_FAILURE() << "unexpected MuJoCo "
                << (kind == MujocoMessageKind::kError ? "error" : "warning")
                << ": " << message;
}

class MujocoGuard : public ::testing::Environment {
 public:
  void SetUp() override { SetMujocoMessageListener(&OnMessage); }
  void TearDown() override { SetMujocoMessageListener(nullptr); }
};

}  // namespace

::testing::Environment* InstallMujocoGuard() {
  static ::testing::Environment* const guard =
      ::testing::AddGlobalTestEnvironment(new MujocoGuard);
  return guard;
}

AllowMujocoMessages::AllowMujocoMessages() : start_(g_messages.load()) {
  g_allowed.fetch_add(1);
}

AllowMujocoMessages::~AllowMujocoMessages() { g_allowed.fetch_sub(1); }

int AllowMujocoMessages::count() const { return g_messages.load() - start_; }

}  // namespace shrinkrl::testing
