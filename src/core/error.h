#pragma once
// Error types shared by every module.
//
// UserError: bad input from a user or a peer (a file, an argument, a protocol message).
// Its message names the thing and the value, e.g.
//   "meta/info.json: field 'fps' must be a positive integer, got -3".
// Boundaries (main, each request handler) catch it and report it; nothing else does.
//
// GP_CHECK(cond, msg): an internal invariant; prints file:line and aborts when false.

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace gp {

class UserError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

[[noreturn]] inline void check_failed(const char* expr, const char* msg, const char* file, int line) {
  std::fprintf(stderr, "%s:%d: internal check failed: %s (%s)\n", file, line, expr, msg);
  std::abort();
}

}  // namespace gp

#define GP_CHECK(cond, msg) \
  ((cond) ? static_cast<void>(0) : ::gp::check_failed(#cond, msg, __FILE__, __LINE__))
