// Whole-file reads and crash-safe writes. Thread-safe (no shared state).
#ifndef SHRINKRL_COMMON_FILE_UTIL_H_
#define SHRINKRL_COMMON_FILE_UTIL_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace shrinkrl {

// Writes `contents` to `path` atomically: a temporary file in the same
// directory, fsync, rename over `path`, fsync of the directory. After a
// crash at any point `path` holds either the old or the new contents.
absl::Status WriteFileAtomically(const std::string& path,
                                 const std::string& contents);

// The whole file; NOT_FOUND or a status naming the file on failure.
absl::StatusOr<std::string> ReadFile(const std::string& path);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_FILE_UTIL_H_
