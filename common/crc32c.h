// CRC-32C (Castagnoli), for checksums in on-disk formats. abseil 20220623
// has none. Pure functions, thread-safe.
//
// On x86-64 CPUs with SSE4.2 (checked at run time, so the portable build
// has it too) the CPU's crc32 instruction computes it, 8 bytes at a time;
// elsewhere a byte-wise table does. Both give the same value.
#ifndef SHRINKRL_COMMON_CRC32C_H_
#define SHRINKRL_COMMON_CRC32C_H_

#include <cstdint>
#include <string_view>

namespace shrinkrl {

uint32_t Crc32c(std::string_view data);

// The CRC-32C of a's bytes followed by `data`, given crc = Crc32c(a):
// Crc32cExtend(Crc32c(a), b) == Crc32c(a + b), and Crc32cExtend(0, b) ==
// Crc32c(b).
uint32_t Crc32cExtend(uint32_t crc, std::string_view data);

// The table path alone, whatever the CPU: the reference the tests and the
// benchmark compare the instruction path with.
uint32_t Crc32cPortable(std::string_view data);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_CRC32C_H_
