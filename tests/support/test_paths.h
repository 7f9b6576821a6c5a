// Paths tests need: the shared/ folder beside the checkout (reference
// trajectories) and the build tree (binaries under test).
#ifndef SHRINKRL_TESTS_SUPPORT_TEST_PATHS_H_
#define SHRINKRL_TESTS_SUPPORT_TEST_PATHS_H_

#include <string>

namespace shrinkrl::testing {

// `../shared` seen from the source tree.
std::string SharedDir();
// The CMake build directory (binaries are under it).
std::string BinaryDir();
// A fresh, empty directory under the test's temporary directory.
std::string MakeTempDir(const std::string& prefix);

}  // namespace shrinkrl::testing

#endif  // SHRINKRL_TESTS_SUPPORT_TEST_PATHS_H_
