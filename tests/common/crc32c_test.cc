#include "common/crc32c.h"

#include <string>

#include "common/random.h"
#include "gtest/gtest.h"

namespace shrinkrl {
namespace {

// RFC 3720 B.4 check value for CRC-32C.
TEST(Crc32cTest, MatchesStandardCheckValue) {
  EXPECT_EQ(Crc32c("123456789"), 0xE3069283u);
  EXPECT_EQ(Crc32cPortable("123456789"), 0xE3069283u);
}

// RFC 3720 B.4: 32 bytes of zeros, of ones, and 0, 1, ..., 31 (words of 8
// bytes through the instruction path).
TEST(Crc32cTest, MatchesTheRfc3720Vectors) {
  std::string incrementing(32, '\0');
  for (int i = 0; i < 32; ++i) incrementing[i] = static_cast<char>(i);
  EXPECT_EQ(Crc32c(std::string(32, '\0')), 0x8A9136AAu);
  EXPECT_EQ(Crc32c(std::string(32, '\xff')), 0x62A8AB43u);
  EXPECT_EQ(Crc32c(incrementing), 0x46DD794Eu);
}

TEST(Crc32cTest, EmptyInputIsZero) { EXPECT_EQ(Crc32c(""), 0u); }

// Whichever path the CPU takes, it gives the table's value, at every length
// and alignment (the instruction path reads 8 bytes at a time).
TEST(Crc32cTest, EqualsTheTableAtEveryLengthAndOffset) {
  Rng rng(11);
  std::string bytes(4096 + 16, '\0');
  for (char& c : bytes) c = static_cast<char>(rng.Next() & 0xFF);
  for (size_t offset = 0; offset < 8; ++offset) {
    for (size_t length : {0, 1, 7, 8, 9, 15, 16, 17, 63, 100, 4096}) {
      const std::string_view data(bytes.data() + offset, length);
      EXPECT_EQ(Crc32c(data), Crc32cPortable(data))
          << "offset " << offset << " length " << length;
    }
  }
}

// Extending a checksum piece by piece gives the checksum of the whole, at
// every split point.
TEST(Crc32cTest, ExtendingPieceByPieceEqualsTheWhole) {
  Rng rng(12);
  std::string bytes(300, '\0');
  for (char& c : bytes) c = static_cast<char>(rng.Next() & 0xFF);
  const std::string_view all(bytes);
  EXPECT_EQ(Crc32cExtend(0, all), Crc32c(all));
  for (size_t split = 0; split <= all.size(); ++split) {
    EXPECT_EQ(Crc32cExtend(Crc32c(all.substr(0, split)), all.substr(split)),
              Crc32c(all))
        << "split at " << split;
  }
}

}  // namespace
}  // namespace shrinkrl
