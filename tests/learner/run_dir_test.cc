// CsvWriter (learner/run_dir.h): a resumed run appends to its CSVs only
// when their header is the one this version writes.
#include "learner/run_dir.h"

#include <string>

#include "common/file_util.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/test_paths.h"

namespace shrinkrl {
namespace {

using ::testing::HasSubstr;

TEST(CsvWriterTest, AppendsUnderTheSameHeader) {
  const std::string path = testing::MakeTempDir("csv") + "/m.csv";
  {
    auto w = CsvWriter::Open(path, {"a", "b"});
    ASSERT_TRUE(w.ok()) << w.status();
    ASSERT_TRUE((*w)->Append({"1", "2"}).ok());
  }
  auto again = CsvWriter::Open(path, {"a", "b"});
  ASSERT_TRUE(again.ok()) << again.status();
  ASSERT_TRUE((*again)->Append({"3", "4"}).ok());
  again->reset();
  EXPECT_EQ(*ReadFile(path), "a,b\n1,2\n3,4\n");
}

// A metrics.csv of a version with other columns (e.g. before
// ell_null_over_p) is refused, and left as it was, instead of getting rows
// that do not match its header.
TEST(CsvWriterTest, RefusesAFileWithOtherColumns) {
  const std::string path = testing::MakeTempDir("csv") + "/m.csv";
  ASSERT_TRUE(WriteFileAtomically(path, "a,b\n1,2\n").ok());
  auto w = CsvWriter::Open(path, {"a", "b", "c"});
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(w.status().message(), HasSubstr("its header: a,b"));
  EXPECT_EQ(*ReadFile(path), "a,b\n1,2\n");
}

}  // namespace
}  // namespace shrinkrl
