#include "tests/support/test_paths.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

#include "gtest/gtest.h"

namespace shrinkrl::testing {
namespace {

// The directories MakeTempDir made in this process, removed when it exits
// (kept, and named, when a test failed or SHRINKRL_KEEP_TEST_DIRS is set):
// a suite run otherwise leaves a few hundred MB of run directories,
// checkpoints and logs under /tmp every time.
struct MadeDirs {
  std::mutex mu;
  std::vector<std::string> paths;
  pid_t owner = 0;  // A forked child exiting must not remove them.
};

MadeDirs& Made() {
  static auto* made = new MadeDirs;
  return *made;
}

void RemoveMadeDirs() {
  MadeDirs& made = Made();
  std::lock_guard<std::mutex> lock(made.mu);
  if (getpid() != made.owner) return;
  const ::testing::UnitTest* test = ::testing::UnitTest::GetInstance();
  if (std::getenv("SHRINKRL_KEEP_TEST_DIRS") != nullptr || test->Failed()) {
    for (const std::string& p : made.paths) {
      std::fprintf(stderr, "kept test directory %s\n", p.c_str());
    }
    return;
  }
  for (const std::string& p : made.paths) {
    std::error_code ignored;
    std::filesystem::remove_all(p, ignored);
  }
}

}  // namespace

std::string TestDataDir() { return SHRINKRL_TEST_DATA_DIR; }

std::string BinaryDir() { return SHRINKRL_BINARY_DIR; }

std::string MakeTempDir(const std::string& prefix) {
  std::string tmpl =
      (std::filesystem::path(::testing::TempDir()) / (prefix + "XXXXXX"))
          .string();
  char* made = mkdtemp(tmpl.data());
  if (made == nullptr) return std::string();
  MadeDirs& dirs = Made();
  std::lock_guard<std::mutex> lock(dirs.mu);
  if (dirs.owner != getpid()) {
    dirs.owner = getpid();
    dirs.paths.clear();  // A forked child's copy of its parent's list.
    std::atexit(RemoveMadeDirs);
  }
  dirs.paths.emplace_back(made);
  return dirs.paths.back();
}

}  // namespace shrinkrl::testing
