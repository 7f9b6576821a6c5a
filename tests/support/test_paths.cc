#include "tests/support/test_paths.h"

#include <cstdlib>
#include <filesystem>
#include <string>

#include "gtest/gtest.h"

namespace shrinkrl::testing {

std::string TestDataDir() { return SHRINKRL_TEST_DATA_DIR; }

std::string BinaryDir() { return SHRINKRL_BINARY_DIR; }

std::string MakeTempDir(const std::string& prefix) {
  std::string tmpl =
      (std::filesystem::path(::testing::TempDir()) / (prefix + "XXXXXX"))
          .string();
  char* made = mkdtemp(tmpl.data());
  return made == nullptr ? std::string() : std::string(made);
}

}  // namespace shrinkrl::testing
