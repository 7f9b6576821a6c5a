// Paths tests need: the repository's tests/data/ (reference trajectories)
// and the build tree (binaries under test).
#ifndef SHRINKRL_TESTS_SUPPORT_TEST_PATHS_H_
#define SHRINKRL_TESTS_SUPPORT_TEST_PATHS_H_

#include <string>

namespace shrinkrl::testing {

// `tests/data` of the source tree (see its README.md).
std::string TestDataDir();
// The CMake build directory (binaries are under it).
std::string BinaryDir();
// A fresh, empty directory under the test's temporary directory, removed
// with everything in it when the test process exits, unless a test failed
// or SHRINKRL_KEEP_TEST_DIRS is set (then each kept one is named on stderr).
std::string MakeTempDir(const std::string& prefix);

}  // namespace shrinkrl::testing

#endif  // SHRINKRL_TESTS_SUPPORT_TEST_PATHS_H_
