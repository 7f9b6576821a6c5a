// Whole-file reads and crash-safe writes. Thread-safe (no shared state).
#ifndef SHRINKRL_COMMON_FILE_UTIL_H_
#define SHRINKRL_COMMON_FILE_UTIL_H_

#include <string>
#include <string_view>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace shrinkrl {

// Writes `contents` to `path` atomically: a temporary file in the same
// directory, fsync, rename over `path`, fsync of the directory. After a
// crash at any point `path` holds either the old or the new contents.
absl::Status WriteFileAtomically(const std::string& path,
                                 const std::string& contents);

// Writes what `write` writes to the open file `fd` (named `file` in its
// errors) to `path` atomically, the same way: for contents too large to
// assemble in memory first. A `write` that fails leaves `path` as it was.
absl::Status WriteFileAtomicallyWith(
    const std::string& path,
    absl::FunctionRef<absl::Status(int fd, const std::string& file)> write);

// Writes all of `data` to `fd`; an error names `file`.
absl::Status WriteAll(int fd, std::string_view data, const std::string& file);

// The whole file; NOT_FOUND or a status naming the file on failure.
absl::StatusOr<std::string> ReadFile(const std::string& path);

}  // namespace shrinkrl

#endif  // SHRINKRL_COMMON_FILE_UTIL_H_
