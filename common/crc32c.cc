#include "common/crc32c.h"

#include <array>
#include <cstring>

#if defined(__x86_64__)
#include <nmmintrin.h>
#endif

namespace shrinkrl {
namespace {

constexpr std::array<uint32_t, 256> MakeTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0x82F63B78u : c >> 1;
    table[i] = c;
  }
  return table;
}

constexpr std::array<uint32_t, 256> kTable = MakeTable();

// `crc` is the running value (pre- and post-inverted by the callers).
uint32_t TableUpdate(uint32_t crc, std::string_view data) {
  for (unsigned char byte : data)
    crc = kTable[(crc ^ byte) & 0xFF] ^ (crc >> 8);
  return crc;
}

#if defined(__x86_64__)
// The crc32 instruction computes exactly this polynomial (reflected), so
// the value equals the table's.
__attribute__((target("sse4.2"))) uint32_t InstructionUpdate(
    uint32_t crc, std::string_view data) {
  const char* p = data.data();
  size_t n = data.size();
  uint64_t c = crc;
  for (; n >= 8; n -= 8, p += 8) {
    uint64_t word;
    std::memcpy(&word, p, 8);
    c = _mm_crc32_u64(c, word);
  }
  uint32_t c32 = static_cast<uint32_t>(c);
  for (; n > 0; --n, ++p) {
    c32 = _mm_crc32_u8(c32, static_cast<unsigned char>(*p));
  }
  return c32;
}

bool HaveInstruction() {
  static const bool have = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("sse4.2") != 0;
  }();
  return have;
}
#endif

}  // namespace

uint32_t Crc32c(std::string_view data) { return Crc32cExtend(0, data); }

uint32_t Crc32cExtend(uint32_t crc, std::string_view data) {
#if defined(__x86_64__)
  if (HaveInstruction()) {
    return InstructionUpdate(crc ^ 0xFFFFFFFFu, data) ^ 0xFFFFFFFFu;
  }
#endif
  return TableUpdate(crc ^ 0xFFFFFFFFu, data) ^ 0xFFFFFFFFu;
}

uint32_t Crc32cPortable(std::string_view data) {
  return TableUpdate(0xFFFFFFFFu, data) ^ 0xFFFFFFFFu;
}

}  // namespace shrinkrl
