#pragma once
// `gazeprompt policy-serve`: an openpi-protocol websocket policy server (the wire format of
// openpi's serve_policy.py, shared/specs/openpi-protocol.md section 1).
//
// Per connection: GET /healthz -> 200 "OK\n"; a websocket upgrade -> one binary metadata frame
// (msgpack map from Policy::metadata()), then per binary request frame (a msgpack-numpy
// observation) one binary reply {"actions": <f4 [H, D], "server_timing": {"infer_ms": float}}.
// A malformed request, a text frame, or a policy that throws ends only that connection the way
// openpi does: one text frame with the message, then close code 1011. The server never exits
// because of a request.
//
// Threading: one acceptor thread (run()); each connection is served on its own thread with its
// own Policy instance (make_policy() per connection), so policies need not be thread-safe.
// stop() is thread-safe.

#include <atomic>
#include <functional>
#include <memory>
#include <msgpack.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace gp::closedloop {

// An action chunk: `horizon` rows of `dim` values, row-major.
struct ActionChunk {
  int horizon = 0;
  int dim = 0;
  std::vector<float> values;
};

class Policy {
 public:
  virtual ~Policy() = default;
  virtual nlohmann::json metadata() const = 0;
  // `obs` is the decoded request map (serve/msgpack_numpy.h). Throws gp::UserError for an
  // observation it cannot act on.
  virtual ActionChunk infer(const msgpack::object& obs) = 0;
};

struct PolicyServerOptions {
  std::string host = "127.0.0.1";
  unsigned short port = 8000;  // 0 picks a free port (see PolicyServer::port)
  std::function<std::unique_ptr<Policy>()> make_policy;
};

struct PolicyServerStats {
  std::atomic<long> connections{0};
  std::atomic<long> requests{0};
  std::atomic<long> errors{0};
};

class PolicyServer {
 public:
  explicit PolicyServer(PolicyServerOptions options);  // binds; throws gp::UserError when it cannot
  ~PolicyServer();
  PolicyServer(const PolicyServer&) = delete;
  PolicyServer& operator=(const PolicyServer&) = delete;
  unsigned short port() const;
  void run(bool handle_signals = false);  // blocks until stop() (or SIGINT/SIGTERM)
  void stop();
  const PolicyServerStats& stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The reply frame for a chunk, as openpi's server packs it.
std::string pack_action_reply(const ActionChunk& chunk, double infer_ms);

}  // namespace gp::closedloop
