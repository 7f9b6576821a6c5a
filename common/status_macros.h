// Status helpers for code that returns absl::Status / absl::StatusOr.
//
// abseil 20220623 (Debian 12) ships no status macros; these are the few the
// project uses. Header-only, no state.
#ifndef SHRINKRL_COMMON_STATUS_MACROS_H_
#define SHRINKRL_COMMON_STATUS_MACROS_H_

#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define SHRINKRL_CONCAT_INNER_(a, b) a##b
#define SHRINKRL_CONCAT_(a, b) SHRINKRL_CONCAT_INNER_(a, b)

// Returns from the current function if `expr` (an absl::Status) is not OK.
#define RETURN_IF_ERROR(expr)                            \
  do {                                                   \
    ::absl::Status shrinkrl_status_ = (expr);            \
    if (!shrinkrl_status_.ok()) return shrinkrl_status_; \
  } while (false)

// `ASSIGN_OR_RETURN(auto x, MakeX());` declares x from an absl::StatusOr, or
// returns its error from the current function.
#define ASSIGN_OR_RETURN(lhs, expr)                                           \
  SHRINKRL_ASSIGN_OR_RETURN_IMPL_(SHRINKRL_CONCAT_(statusor_, __LINE__), lhs, \
                                  expr)
#define SHRINKRL_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                    \
  if (!tmp.ok()) return std::move(tmp).status();        \
  lhs = std::move(tmp).value()

#endif  // SHRINKRL_COMMON_STATUS_MACROS_H_
