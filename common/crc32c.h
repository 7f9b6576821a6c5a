// CRC-32C (Castagnoli), for checksums in on-disk formats. abseil 20220623
// has none. Pure function, thread-safe.
#ifndef SHRINKRL_COMMON_CRC32C_H_
#define SHRINKRL_COMMON_CRC32C_H_

#include <cstdint>
#include <string_view>

namespace shrinkrl {

uint32_t Crc32c(std::string_view data);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_CRC32C_H_
