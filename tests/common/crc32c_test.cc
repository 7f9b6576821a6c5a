#include "common/crc32c.h"

#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

// RFC 3720 B.4 check value for CRC-32C.
TEST(Crc32cTest, MatchesStandardCheckValue) {
  EXPECT_EQ(Crc32c("123456789"), 0xE3069283u);
}

TEST(Crc32cTest, EmptyInputIsZero) { EXPECT_EQ(Crc32c(""), 0u); }

}  // namespace
}  // namespace shrinkrl
