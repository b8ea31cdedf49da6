#pragma once
// Prerequisites of a test (the Python environment, chromium, the `gazeprompt` binary): a test
// whose prerequisite is missing must not pass.
//
// GP_REQUIRE(condition, message): when `condition` is false, the test is skipped (GoogleTest
// prints "[  SKIPPED ]", which gp_add_gtest's SKIP_REGULAR_EXPRESSION turns into a skipped CTest
// test), except under CI (environment variable CI == "true"), where it fails. Use it only in
// functions returning void (like GTEST_SKIP and FAIL).

#include <gtest/gtest.h>

#include <cstdlib>
#include <string_view>

namespace gp::testing {

// True when the environment variable CI is exactly "true" (GitHub Actions, GitLab and most CI
// services set it so).
inline bool in_ci() {
  const char* v = std::getenv("CI");
  return v != nullptr && std::string_view(v) == "true";
}

}  // namespace gp::testing

#define GP_REQUIRE(condition, message)                                                       \
  do {                                                                                       \
    if (!(condition)) {                                                                      \
      if (::gp::testing::in_ci()) {                                                          \
        FAIL() << "missing prerequisite under CI=true (a failure, not a skip): " << message; \
      } else {                                                                               \
        GTEST_SKIP() << "missing prerequisite: " << message;                                 \
      }                                                                                      \
    }                                                                                        \
  } while (0)
