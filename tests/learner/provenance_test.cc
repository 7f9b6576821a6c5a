// ProvenanceJson (learner/provenance.h): the commit a run names is the one
// its binary was built from.
#include "learner/provenance.h"

#include <array>
#include <cstdio>
#include <memory>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

// `git rev-parse HEAD` of the source tree, or "unknown" outside git.
std::string SourceHead() {
  const std::string command =
      "git -C '" + testing::TestDataDir() + "' rev-parse HEAD 2>/dev/null";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"),
                                             pclose);
  std::string out;
  std::array<char, 128> buffer;
  while (pipe != nullptr && fgets(buffer.data(), buffer.size(), pipe.get())) {
    out += buffer.data();
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) {
    out.pop_back();
  }
  return out.empty() ? "unknown" : out;
}

// The commit is taken at build time (learner/git_commit.cmake), so a test
// binary built from this tree names the tree's HEAD (followed by "-dirty"
// when files were edited but not committed).
TEST(ProvenanceTest, NamesTheCommitTheBinaryWasBuiltFrom) {
  EXPECT_THAT(ProvenanceJson("hopper", 0x1234abcd),
              HasSubstr("\"git_commit\": \"" + SourceHead()));
}

TEST(ProvenanceTest, NamesTheTaskAndItsContentHash) {
  EXPECT_THAT(ProvenanceJson("point_reach", 0x0badf00d),
              AllOf(HasSubstr("\"task\": \"point_reach\""),
                    HasSubstr("\"task_hash\": \"0badf00d\"")));
}

}  // namespace
}  // namespace shrinkrl
