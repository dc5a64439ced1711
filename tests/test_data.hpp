#pragma once
// Where the shared public data lives, and the rule for tests that need it: skip, loudly,
// when the folder is absent (it is never copied into the repository).
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace skylane::test {

inline std::filesystem::path shared_data(const std::string& rel) {
  return std::filesystem::path(SKYLANE_SHARED_DATA) / rel;
}

inline std::filesystem::path source_dir(const std::string& rel = "") {
  return std::filesystem::path(SKYLANE_SOURCE_DIR) / rel;
}

}  // namespace skylane::test

// Use at the top of a test body: skips with the missing path in the message.
#define SKYLANE_REQUIRE_DATA(path_expr)                                                       \
  do {                                                                                       \
    if (!std::filesystem::exists(path_expr))                                                 \
      GTEST_SKIP() << "shared data not found: " << (path_expr).string()                      \
                   << " (the ../shared/data folder is absent; this test needs it)";          \
  } while (0)

// Substring check with both texts in the failure message (error messages, tables, CSV).
#ifndef EXPECT_HAS
#define EXPECT_HAS(haystack, needle)                                                            \
  EXPECT_NE((haystack).find(needle), std::string::npos) << "missing: " << (needle) << "\nin:\n" \
                                                        << (haystack)
#endif
