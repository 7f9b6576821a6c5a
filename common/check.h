// CHECK for programmer errors (broken invariants), never for user input:
// user-facing failures return absl::Status instead. Header-only.
#ifndef SHRINKRL_COMMON_CHECK_H_
#define SHRINKRL_COMMON_CHECK_H_

#include <cstdio>
#include <cstdlib>

#define SHRINKRL_CHECK(cond, msg)                                      \
  do {                                                                 \
    if (!(cond)) {                                                     \
      std::fprintf(stderr, "%s:%d: check failed: %s (%s)\n", __FILE__, \
                   __LINE__, #cond, msg);                              \
      std::abort();                                                    \
    }                                                                  \
  } while (false)

#endif  // SHRINKRL_COMMON_CHECK_H_
