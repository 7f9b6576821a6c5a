// Test guard for code that calls MuJoCo: while installed, every MuJoCo error
// or warning callback (on any thread) is a test failure, unless the test
// holds an AllowMujocoMessages for a deliberate one. Thread-safe.
// Use once per test program, at namespace scope:
//   const auto* const kMujocoGuard = shrinkrl::testing::InstallMujocoGuard();
#ifndef SHRINKRL_TESTS_SUPPORT_MUJOCO_GUARD_H_
#define SHRINKRL_TESTS_SUPPORT_MUJOCO_GUARD_H_

#include "gtest/gtest.h"

namespace shrinkrl::testing {

// Registers the guard as a GoogleTest global environment (owned by
// GoogleTest); returns it. Idempotent.
::testing::Environment* InstallMujocoGuard();

// While alive (on any thread), MuJoCo messages are expected, not failures.
// count() is how many arrived during its lifetime.
class AllowMujocoMessages {
 public:
  AllowMujocoMessages();
  ~AllowMujocoMessages();
  AllowMujocoMessages(const AllowMujocoMessages&) = delete;
  AllowMujocoMessages& operator=(const AllowMujocoMessages&) = delete;

  int count() const;

 private:
  int start_;
};

}  // namespace shrinkrl::testing

#endif  // SHRINKRL_TESTS_SUPPORT_MUJOCO_GUARD_H_
