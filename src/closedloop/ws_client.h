#pragma once
// A blocking openpi-protocol websocket client (shared/specs/openpi-protocol.md section 1): connect,
// read the server's metadata frame, then one request frame -> one reply frame at a time.
// No compression, no message size limit, as openpi's client. Every wait is bounded by the
// timeout given at construction.
//
// Errors: an unreachable server, a handshake failure, a timeout or a closed connection throws
// gp::UserError naming the URL and the stage; a text reply (openpi's error frame) throws
// ServerError holding the server's text. Thread-safety: one thread per client.

#include <memory>
#include <string>
#include <string_view>

#include "core/error.h"

namespace gp::closedloop {

struct ServerError : UserError {
  using UserError::UserError;
};

class WsClient {
 public:
  WsClient(const std::string& url, double timeout_s);
  ~WsClient();
  WsClient(const WsClient&) = delete;
  WsClient& operator=(const WsClient&) = delete;

  const std::string& metadata() const;  // raw msgpack bytes of the first frame
  std::string request(std::string_view frame);
  void close();  // a normal close (1000); never throws

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gp::closedloop
