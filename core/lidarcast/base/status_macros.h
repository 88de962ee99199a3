// Early-return helpers for absl::Status / absl::StatusOr, as used across lidarcast.
#pragma once

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define LIDARCAST_CONCAT_INNER(a, b) a##b
#define LIDARCAST_CONCAT(a, b) LIDARCAST_CONCAT_INNER(a, b)

#define LIDARCAST_RETURN_IF_ERROR(expr)        \
  do {                                         \
    ::absl::Status lidarcast_status_ = (expr); \
    if (!lidarcast_status_.ok()) {             \
      return lidarcast_status_;                \
    }                                          \
  } while (false)

// lhs may be a declaration ("PointCloud cloud"), so neither it nor the temporary's name can be
// parenthesised.
// NOLINTBEGIN(bugprone-macro-parentheses)
#define LIDARCAST_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                                    \
  if (!tmp.ok()) {                                      \
    return tmp.status();                                \
  }                                                     \
  lhs = std::move(*tmp)
// NOLINTEND(bugprone-macro-parentheses)

#define LIDARCAST_ASSIGN_OR_RETURN(lhs, expr) \
  LIDARCAST_ASSIGN_OR_RETURN_IMPL(LIDARCAST_CONCAT(lidarcast_statusor_, __LINE__), lhs, expr)
