#pragma once
// `gazeprompt serve`: an openpi websocket proxy between a robot client and an unchanged policy
// server (protocol facts: shared/specs/openpi-protocol.md; docs/serve.md).
//
// Per client connection, in order:
//   1. HTTP: GET /healthz -> 200 "OK\n" (openpi's health check); a non-upgrade request -> 426.
//   2. A websocket upgrade opens this client's own upstream connection (`upstream` URL) and
//      reads the upstream's metadata frame; failure -> HTTP 502 naming the upstream and reason.
//      Then the client's handshake is accepted and the metadata frame is relayed byte for byte.
//   3. Each binary request frame goes through this connection's RequestProcessor (its own cue
//      source and streaming state; serve/processor.h), is forwarded upstream, and the reply is
//      returned with the "gazeprompt" key added. Requests are handled strictly in turn; frames
//      sent before the previous reply are queued (at most 16).
//      Cut-through (`cut_through`, the default): a request that arrives with nothing in flight
//      or queued is forwarded while it is still arriving, as the frames of one fragmented
//      websocket message, as far as RequestProcessor::final_prefix allows (all of it for
//      `--cue none`, nothing ahead of the whole frame for a cue that draws). The message's last
//      frame is sent only after the whole request has been validated and drawn on, so the
//      upstream never receives a complete request that failed; a request that fails midway
//      leaves the upstream a partial message and a closed connection.
//   4. Errors end only that connection, the way openpi's server reports them: one text frame
//      with the message, then close code 1011. Covered: malformed/truncated msgpack, missing head
//      key, wrong dtype or shape, a text request frame, a frame over `max_message_bytes`, an
//      upstream that closes, fails, sends a text (error) frame (its text is relayed), or does
//      not reply within `upstream_timeout_s`.
// Both websocket sides run without compression and keep reading at all times, so pings from the
// client and from the upstream are answered even while a request is in flight.
//
// Threading: one Asio io_context run by `threads` threads; each connection is serialised on its
// own strand, and its cue is computed on that strand (a gaze cue's prediction therefore
// occupies one pool thread while it runs). ProxyServer's methods are thread-safe.

#include <atomic>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>

#include "core/cue.h"
#include "serve/processor.h"

namespace gp::serve {

struct UpstreamUrl {
  std::string host;
  std::string port;    // decimal
  std::string target;  // path, "/" when absent
  std::string text;    // as given
};

// Parses "ws://HOST[:PORT][/PATH]" (PORT defaults to 80). Throws gp::UserError otherwise
// (wss:// is not supported).
UpstreamUrl parse_upstream_url(const std::string& url);

struct ProxyOptions {
  std::string upstream;            // ws://HOST:PORT
  std::string host = "127.0.0.1";  // bind address
  unsigned short port = 8000;      // 0 picks a free port (see ProxyServer::port)
  std::size_t max_message_bytes = 64u << 20;
  double upstream_timeout_s = 60.0;  // connect+handshake+metadata, and each reply
  int threads = 0;                   // 0: max(2, hardware threads)
  bool cut_through = true;           // false: every request is received whole, then forwarded
  ProcessorOptions processor;
  // Builds one cue source per client connection (the connection's own streaming state).
  std::function<std::unique_ptr<CueSource>()> make_cue;
};

struct ProxyStats {
  std::atomic<long> connections{0};  // accepted websocket sessions, total
  std::atomic<long> active{0};       // open websocket sessions
  std::atomic<long> requests{0};     // replies delivered
  std::atomic<long> errors{0};       // sessions ended by an error
};

class ProxyServer {
 public:
  // Binds and listens; throws gp::UserError for a bad upstream URL or an address in use.
  explicit ProxyServer(ProxyOptions options);
  ~ProxyServer();
  ProxyServer(const ProxyServer&) = delete;
  ProxyServer& operator=(const ProxyServer&) = delete;

  unsigned short port() const;  // the bound port
  // Serves until stop() (or SIGINT/SIGTERM when handle_signals). Blocks the caller.
  void run(bool handle_signals = false);
  void stop();
  const ProxyStats& stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gp::serve
