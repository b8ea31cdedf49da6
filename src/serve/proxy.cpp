#include "serve/proxy.h"

#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <deque>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include "core/error.h"

namespace gp::serve {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;
using error_code = beast::error_code;

constexpr std::size_t kMaxQueued = 16;
constexpr std::size_t kReadChunk = 1u << 20;
constexpr std::size_t kMinReadChunk = 64u << 10;
constexpr std::size_t kMinStreamPart = 32u << 10;  // smaller parts of a cut-through request wait

double seconds_since_epoch(Clock::time_point t) {
  return std::chrono::duration<double>(t.time_since_epoch()).count();
}

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

struct Shared {
  ProxyOptions options;
  UpstreamUrl upstream;
  ProxyStats stats;
};

// The upstream half of a Session: the websocket client connection to the policy server. It
// runs on the Session's strand (the executor it is made with); the Session keeps it alive, and
// every handler given to it holds the Session.
class UpstreamLink {
 public:
  UpstreamLink(const asio::any_io_executor& executor, const UpstreamUrl& url)
      : url_(url), resolver_(executor), ws_(executor) {}

  // resolve -> TCP connect -> websocket handshake -> the policy's metadata frame, all before
  // `deadline`. done(stage, ec, metadata): on failure `stage` names the step that failed.
  template <class Done>
  void connect(Clock::time_point deadline, Done done) {
    deadline_ = deadline;
    resolver_.async_resolve(
        url_.host, url_.port,
        [this, done = std::move(done)](error_code ec, tcp::resolver::results_type results) {
          if (ec) return done("resolve", ec, std::string());
          on_resolve(std::move(results), std::move(done));
        });
  }

  // Sends one request frame (binary). Beast allows one write in flight per stream until its
  // completion handler has run, and a fast upstream can reply before that handler runs; a frame
  // sent meanwhile waits (at most one can: one request is in flight at a time). The link owns
  // the bytes until they are written, then keeps the emptied buffer (its memory) for
  // take_spare(). on_error(ec) when a write fails.
  template <class OnError>
  void send(beast::flat_buffer frame, OnError on_error) {
    if (writing_) {
      waiting_.emplace(std::move(frame));
      return;
    }
    writing_ = true;
    in_flight_ = std::move(frame);
    ws_.binary(true);
    ws_.async_write(in_flight_.data(),
                    [this, on_error = std::move(on_error)](error_code e, std::size_t) mutable {
                      writing_ = false;
                      spare_ = std::move(in_flight_);
                      spare_.clear();
                      in_flight_ = beast::flat_buffer();
                      if (e) return on_error(e);
                      if (waiting_) {
                        beast::flat_buffer next = std::move(*waiting_);
                        waiting_.reset();
                        send(std::move(next), std::move(on_error));
                      }
                    });
  }

  // Sends `bytes` as the next frame of a message sent in parts: the first part opens a binary
  // message, the part with `fin` ends it. The caller keeps the bytes valid until done(ec) runs.
  // Only while !writing(); send() is not used while a message is open.
  template <class Done>
  void send_part(asio::const_buffer bytes, bool fin, Done done) {
    writing_ = true;
    ws_.binary(true);
    ws_.async_write_some(fin, bytes, [this, done = std::move(done)](error_code e, std::size_t) mutable {
      writing_ = false;
      done(e);
    });
  }

  bool writing() const { return writing_; }

  // The buffer of the last frame written, emptied, with its capacity (or an empty buffer): the
  // session reads the next request into it, so a steady stream of requests allocates nothing.
  beast::flat_buffer take_spare() { return std::exchange(spare_, beast::flat_buffer()); }

  // Reads one frame: handler(ec, bytes, text).
  template <class Handler>
  void read(Handler handler) {
    ws_.async_read(buffer_, [this, handler = std::move(handler)](error_code ec, std::size_t) {
      std::string frame = beast::buffers_to_string(buffer_.data());
      buffer_.consume(buffer_.size());
      handler(ec, std::move(frame), !ec && ws_.got_text());
    });
  }

  void close() {
    waiting_.reset();
    error_code ignored;
    auto& sock = beast::get_lowest_layer(ws_).socket();
    if (sock.is_open()) {
      sock.shutdown(tcp::socket::shutdown_both, ignored);
      sock.close(ignored);
    }
  }

 private:
  template <class Done>
  void on_resolve(tcp::resolver::results_type results, Done done) {
    beast::get_lowest_layer(ws_).expires_at(deadline_);
    beast::get_lowest_layer(ws_).async_connect(
        results, [this, done = std::move(done)](error_code ec, const tcp::endpoint&) mutable {
          if (ec) return done("connect", ec, std::string());
          beast::get_lowest_layer(ws_).socket().set_option(tcp::no_delay(true), ec);
          ws_.read_message_max(0);  // openpi: max_size=None
          // As a websocket client the proxy masks what it sends; Beast masks through this buffer,
          // so the default 4 KB would split a 450 KB observation into ~110 send() calls.
          ws_.write_buffer_bytes(256 * 1024);
          ws_.auto_fragment(false);
          beast::get_lowest_layer(ws_).expires_at(deadline_);
          ws_.async_handshake(url_.host + ":" + url_.port, url_.target,
                              [this, done = std::move(done)](error_code e) mutable {
                                if (e) return done("websocket handshake", e, std::string());
                                read_metadata(std::move(done));
                              });
        });
  }

  template <class Done>
  void read_metadata(Done done) {
    beast::get_lowest_layer(ws_).expires_at(deadline_);
    read([this, done = std::move(done)](error_code ec, std::string frame, bool text) {
      if (ec) return done("metadata frame", ec, std::string());
      if (text)
        return done("metadata frame", asio::error::make_error_code(asio::error::invalid_argument),
                    std::string());
      beast::get_lowest_layer(ws_).expires_never();  // replies are timed by the Session's timer
      done("", error_code(), std::move(frame));
    });
  }

  const UpstreamUrl& url_;
  tcp::resolver resolver_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  Clock::time_point deadline_{};
  bool writing_ = false;                       // an async_write has not completed yet
  beast::flat_buffer in_flight_;               // the bytes of that write
  beast::flat_buffer spare_;                   // a written frame's buffer, emptied, for reuse
  std::optional<beast::flat_buffer> waiting_;  // the next frame, sent when it completes
};

// One client connection and its own upstream connection, driven by completion handlers on the
// accepted socket's strand (ProxyServer accepts onto make_strand), which every stream, the
// resolver and the timer share: a Session's handlers never run concurrently even with several
// I/O threads, and each stream has at most one read and one write outstanding. Every handler
// holds `self`, so the Session lives while any operation is pending and dies with the last.
//
// Phases, in order:
//   HTTP      read_http -> on_http: /healthz and non-upgrade requests get a plain HTTP answer;
//             an upgrade request goes on (the client is not accepted yet, so a failing upstream
//             can still be answered with HTTP 502).
//   upstream  connect_upstream: UpstreamLink::connect (resolve, connect, handshake, the policy's
//             metadata frame) -> on_upstream_metadata (RequestProcessor made, client websocket
//             accepted) -> on_accept (the metadata forwarded to the client).
//   steady    two independent read loops: read_client (requests queue in pending_, at most
//             kMaxQueued) and read_upstream (one reply per request). One request is in flight at
//             a time: process_next (draw the cue, arm the timer) -> UpstreamLink::send ->
//             on_upstream_read (reply + "gazeprompt" key) -> client write -> on_client_write ->
//             process_next. openpi's protocol is strictly request/reply, so replies match
//             requests by order; request_id_ / replied_id_ tell a stale timer or an unsolicited
//             frame from the current reply.
//             Cut-through (ProxyOptions::cut_through): a request whose first part arrives with
//             nothing in flight or queued and the upstream idle is sent on from client_buffer_
//             while it arrives (pump_upstream, UpstreamLink::send_part). No further read is made
//             into client_buffer_ that would reallocate it under a write in flight
//             (read_deferred_), and the next request is read only after the last part is written.
//   ending    fail(message): once; closes the upstream, then sends the error as a text frame and
//             a close frame as openpi's server does (after any client write in progress:
//             error_pending_). end_session: the client went away; close both sockets.
// closing_ makes every handler that runs after an ending return at once.
class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, std::shared_ptr<Shared> shared)
      : shared_(std::move(shared)),
        client_tcp_(std::move(socket)),
        upstream_(client_tcp_.get_executor(), shared_->upstream),
        timer_(client_tcp_.get_executor()) {
    error_code ec;
    const auto ep = client_tcp_.socket().remote_endpoint(ec);
    peer_ = ec ? std::string("?") : ep.address().to_string() + ":" + std::to_string(ep.port());
  }

  ~Session() {
    if (accepted_) shared_->stats.active.fetch_sub(1);
  }

  void start() {
    asio::dispatch(client_tcp_.get_executor(), [self = shared_from_this()] { self->read_http(); });
  }

 private:
  const ProxyOptions& opts() const { return shared_->options; }
  std::chrono::milliseconds upstream_timeout() const {
    return std::chrono::milliseconds(static_cast<long long>(opts().upstream_timeout_s * 1000.0));
  }

  void log(const std::string& what) const {
    std::fprintf(stderr, "gazeprompt serve: client %s: %s\n", peer_.c_str(), what.c_str());
  }

  // ---- HTTP phase ----
  void read_http() {
    parser_.emplace();
    parser_->header_limit(16 * 1024);
    parser_->body_limit(64 * 1024);
    client_tcp_.expires_after(std::chrono::seconds(30));
    http::async_read(client_tcp_, http_buffer_, *parser_,
                     [self = shared_from_this()](error_code ec, std::size_t) { self->on_http(ec); });
  }

  void on_http(error_code ec) {
    if (ec) return;  // not even a request: nothing to answer
    request_ = parser_->release();
    if (request_.target() == "/healthz") {
      send_http(http::status::ok, "OK\n");
    } else if (!websocket::is_upgrade(request_)) {
      send_http(http::status::upgrade_required, "gazeprompt serve: this is an openpi websocket endpoint\n");
    } else {
      connect_upstream();
    }
  }

  void send_http(http::status status, std::string body) {
    auto res = std::make_shared<http::response<http::string_body>>(status, request_.version());
    res->set(http::field::content_type, "text/plain; charset=utf-8");
    res->keep_alive(false);
    res->body() = std::move(body);
    res->prepare_payload();
    client_tcp_.expires_after(std::chrono::seconds(10));
    http::async_write(client_tcp_, *res, [self = shared_from_this(), res](error_code, std::size_t) {
      error_code ignored;
      self->client_tcp_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    });
  }

  // ---- upstream connection ----
  void connect_upstream() {
    upstream_.connect(
        Clock::now() + upstream_timeout(),
        [self = shared_from_this()](const std::string& stage, error_code ec, std::string metadata) {
          if (ec) return self->upstream_failed(stage, ec);
          self->on_upstream_metadata(std::move(metadata));
        });
  }

  void upstream_failed(const std::string& stage, error_code ec) {
    const std::string msg = "gazeprompt serve: cannot reach upstream " + shared_->upstream.text + " (" +
                            stage + ": " + ec.message() + ")\n";
    log(msg.substr(0, msg.size() - 1));
    send_http(http::status::bad_gateway, msg);
  }

  void on_upstream_metadata(std::string metadata) {
    metadata_ = std::move(metadata);
    try {
      processor_.emplace(opts().processor, opts().make_cue());
    } catch (const std::exception& e) {
      log(std::string("cannot create the cue source: ") + e.what());
      send_http(http::status::internal_server_error, std::string("gazeprompt serve: ") + e.what() + "\n");
      return;
    }
    client_ws_.emplace(std::move(client_tcp_));
    beast::get_lowest_layer(*client_ws_).expires_never();
    client_ws_->set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    client_ws_->read_message_max(0);  // the limit is enforced in on_client_read, with a message
    client_ws_->auto_fragment(false);
    error_code ignored;
    beast::get_lowest_layer(*client_ws_).socket().set_option(tcp::no_delay(true), ignored);
    client_ws_->async_accept(request_, [self = shared_from_this()](error_code e) { self->on_accept(e); });
  }

  void on_accept(error_code ec) {
    if (ec) {
      log("websocket handshake failed: " + ec.message());
      close_upstream();
      return;
    }
    accepted_ = true;
    shared_->stats.connections.fetch_add(1);
    shared_->stats.active.fetch_add(1);
    client_ws_->binary(true);
    writing_ = true;
    client_ws_->async_write(asio::buffer(metadata_), [self = shared_from_this()](error_code e, std::size_t) {
      self->writing_ = false;
      if (e) return self->end_session();
      self->read_client();
      self->read_upstream();
    });
  }

  // ---- steady state ----
  void read_client() {
    if (closing_) return;
    const std::size_t limit = opts().max_message_bytes;
    const std::size_t have = client_buffer_.size();
    const std::size_t room = have <= limit ? limit - have + 1 : 1;
    // Read into the buffer's free capacity when it has some (a recycled request buffer), so a
    // request of the usual size lands without the buffer growing and copying.
    const std::size_t free_space = client_buffer_.capacity() - have;
    if (streaming_ && free_space < kMinReadChunk && upstream_.writing()) {
      read_deferred_ = true;  // growing the buffer would move bytes the upstream write is reading
      return;
    }
    const std::size_t chunk = free_space >= kMinReadChunk ? free_space : kReadChunk;
    client_ws_->async_read_some(
        client_buffer_, std::min(chunk, room),
        [self = shared_from_this()](error_code ec, std::size_t) { self->on_client_read(ec); });
  }

  void on_client_read(error_code ec) {
    if (closing_) return;
    if (ec) {
      if (ec != websocket::error::closed && ec != asio::error::eof && ec != asio::error::connection_reset) {
        log("read failed: " + ec.message());
      }
      return end_session();
    }
    if (client_buffer_.size() > opts().max_message_bytes) {
      return fail("request frame exceeds --max-message-bytes " + std::to_string(opts().max_message_bytes) +
                  " (received " + std::to_string(client_buffer_.size()) + " bytes so far)");
    }
    if (client_ws_->got_text()) {
      return fail("request: expected a binary msgpack frame, got a text frame");
    }
    const bool first_part = !mid_message_;
    mid_message_ = !client_ws_->is_message_done();
    if (first_part && opts().cut_through && !in_flight_ && pending_.empty() && !upstream_.writing()) {
      streaming_ = true;
      streamed_ = 0;
      in_flight_ = true;
    }
    if (streaming_) return on_streamed_part();
    if (mid_message_) return read_client();
    if (pending_.size() >= kMaxQueued) {
      return fail("more than " + std::to_string(kMaxQueued) + " requests sent without waiting for replies");
    }
    const std::size_t size = client_buffer_.size();
    pending_.push_back(Pending{std::move(client_buffer_), Clock::now()});
    client_buffer_ = upstream_.take_spare();
    if (client_buffer_.capacity() < size) client_buffer_.reserve(size);
    process_next();
    read_client();
  }

  void process_next() {
    if (closing_ || in_flight_ || pending_.empty()) return;
    current_ = std::move(pending_.front());
    pending_.pop_front();
    in_flight_ = true;
    if (!draw_on(current_.buffer)) return;
    request_sent();
    upstream_.send(std::move(current_.buffer), [self = shared_from_this()](error_code e) {
      if (!self->closing_) self->forwarding_failed(e);
    });
  }

  // Validates the whole request in `request` and draws the cue into it (step_); false after
  // fail() when the request is bad.
  bool draw_on(beast::flat_buffer& request) {
    auto bytes = request.data();
    try {
      step_ = processor_->process_request(static_cast<char*>(bytes.data()), bytes.size(),
                                          seconds_since_epoch(current_.received));
    } catch (const std::exception& e) {
      fail(e.what());
      return false;
    }
    return true;
  }

  void forwarding_failed(error_code ec) {
    fail("forwarding to upstream " + shared_->upstream.text + " failed: " + ec.message());
  }

  // The current request's last byte is on its way upstream: time the reply.
  void request_sent() {
    sent_upstream_ = Clock::now();
    const unsigned long long id = ++request_id_;
    timer_.expires_after(upstream_timeout());
    timer_.async_wait([self = shared_from_this(), id](error_code e) { self->on_timer(e, id); });
  }

  // ---- cut-through requests ----
  void on_streamed_part() {
    if (mid_message_) {
      pump_upstream();
      return read_client();
    }
    current_ = Pending{beast::flat_buffer(), Clock::now()};
    if (draw_on(client_buffer_)) pump_upstream();
  }

  // Once the request has fully arrived (!mid_message_) it has also been drawn on: a request that
  // fails there ends the session (closing_) before anything else runs.
  void pump_upstream() {
    if (closing_ || !streaming_ || upstream_.writing()) return;
    const bool fin = !mid_message_;
    const auto bytes = client_buffer_.data();
    const std::size_t ready = fin ? bytes.size() : processor_->final_prefix(bytes.size());
    if (!fin && ready < streamed_ + kMinStreamPart) return;
    const asio::const_buffer part(static_cast<const char*>(bytes.data()) + streamed_, ready - streamed_);
    streamed_ = ready;
    if (fin) request_sent();
    upstream_.send_part(part, fin,
                        [self = shared_from_this(), fin](error_code e) { self->on_part_written(e, fin); });
  }

  void on_part_written(error_code ec, bool fin) {
    if (closing_) return;
    if (ec) return forwarding_failed(ec);
    if (fin) {
      streaming_ = false;
      read_deferred_ = false;
      client_buffer_.clear();
      return read_client();
    }
    if (read_deferred_) {
      read_deferred_ = false;
      read_client();
    }
    pump_upstream();
  }

  void on_timer(error_code ec, unsigned long long id) {
    if (ec || closing_ || !in_flight_ || id != request_id_ || replied_id_ == id) return;
    fail("upstream " + shared_->upstream.text + " did not reply within " +
         std::to_string(opts().upstream_timeout_s) + " s");
  }

  void read_upstream() {
    if (closing_) return;
    upstream_.read([self = shared_from_this()](error_code ec, std::string frame, bool text) {
      self->on_upstream_read(ec, std::move(frame), text);
    });
  }

  void on_upstream_read(error_code ec, std::string frame, bool text) {
    if (closing_) return;
    if (ec) {
      return fail("upstream " + shared_->upstream.text + " closed the connection (" + ec.message() + ")");
    }
    if (!in_flight_ || replied_id_ == request_id_) {
      return fail("upstream " + shared_->upstream.text + " sent a frame with no request outstanding");
    }
    replied_id_ = request_id_;
    timer_.cancel();
    const auto got = Clock::now();
    if (text) {
      return fail("upstream policy server error:\n" + frame);
    }
    try {
      response_ = processor_->process_response(frame, step_, ms_between(sent_upstream_, got),
                                               ms_between(current_.received, Clock::now()));
    } catch (const std::exception& e) {
      return fail(e.what());
    }
    read_upstream();
    writing_ = true;
    client_ws_->binary(true);
    client_ws_->async_write(asio::buffer(response_), [self = shared_from_this()](error_code e, std::size_t) {
      self->on_client_write(e);
    });
  }

  void on_client_write(error_code ec) {
    writing_ = false;
    if (ec) {
      log("write failed: " + ec.message());
      return end_session();
    }
    shared_->stats.requests.fetch_add(1);
    in_flight_ = false;
    current_ = Pending{};
    if (error_pending_) return send_error();
    process_next();
  }

  // ---- endings ----
  void fail(const std::string& message) {
    if (closing_) return;
    closing_ = true;
    shared_->stats.errors.fetch_add(1);
    log("error: " + message);
    error_text_ = "gazeprompt serve: " + message;
    timer_.cancel();
    close_upstream();
    if (writing_) {
      error_pending_ = true;
    } else {
      send_error();
    }
  }

  void send_error() {
    error_pending_ = false;
    writing_ = true;
    client_ws_->text(true);
    client_ws_->async_write(
        asio::buffer(error_text_), [self = shared_from_this()](error_code ec, std::size_t) {
          self->writing_ = false;
          if (ec) return self->shutdown_client();
          self->client_ws_->async_close(
              websocket::close_reason(websocket::close_code::internal_error,
                                      "Internal server error. Traceback included in previous frame."),
              [self](error_code) { self->shutdown_client(); });
        });
  }

  void end_session() {
    closing_ = true;
    timer_.cancel();
    close_upstream();
    shutdown_client();
  }

  void close_upstream() { upstream_.close(); }

  void shutdown_client() {
    if (!client_ws_) return;
    error_code ignored;
    auto& sock = beast::get_lowest_layer(*client_ws_).socket();
    if (sock.is_open()) {
      sock.shutdown(tcp::socket::shutdown_both, ignored);
      sock.close(ignored);
    }
  }

  struct Pending {
    beast::flat_buffer buffer;
    Clock::time_point received{};
  };

  std::shared_ptr<Shared> shared_;
  beast::tcp_stream client_tcp_;
  UpstreamLink upstream_;
  asio::steady_timer timer_;
  std::optional<websocket::stream<beast::tcp_stream>> client_ws_;
  std::string peer_;

  beast::flat_buffer http_buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  http::request<http::string_body> request_;
  std::string metadata_;

  std::optional<RequestProcessor> processor_;
  beast::flat_buffer client_buffer_;
  std::deque<Pending> pending_;
  Pending current_;
  StepInfo step_;
  std::string response_;
  Clock::time_point sent_upstream_{};
  unsigned long long request_id_ = 0;
  unsigned long long replied_id_ = 0;
  bool in_flight_ = false;
  bool writing_ = false;
  bool closing_ = false;
  bool accepted_ = false;
  bool error_pending_ = false;
  std::string error_text_;
  bool mid_message_ = false;    // client_buffer_ holds part of a request still arriving
  bool streaming_ = false;      // client_buffer_'s request is being forwarded cut-through
  std::size_t streamed_ = 0;    // ... bytes of it handed to the upstream
  bool read_deferred_ = false;  // read_client waits for the part being written
};

}  // namespace

UpstreamUrl parse_upstream_url(const std::string& url) {
  const std::string scheme = "ws://";
  if (url.rfind("wss://", 0) == 0)
    throw UserError("--upstream '" + url + "': wss:// is not supported, use ws://");
  if (url.rfind(scheme, 0) != 0) throw UserError("--upstream '" + url + "': expected ws://HOST:PORT");
  UpstreamUrl out;
  out.text = url;
  std::string rest = url.substr(scheme.size());
  const std::size_t slash = rest.find('/');
  out.target = slash == std::string::npos ? "/" : rest.substr(slash);
  rest = rest.substr(0, slash);
  const std::size_t colon = rest.rfind(':');
  if (colon != std::string::npos && rest.find(']') == std::string::npos) {
    out.host = rest.substr(0, colon);
    out.port = rest.substr(colon + 1);
  } else {
    out.host = rest;
    out.port = "80";
  }
  if (out.host.empty()) throw UserError("--upstream '" + url + "': missing host");
  if (out.port.empty() || out.port.size() > 5 ||
      out.port.find_first_not_of("0123456789") != std::string::npos || std::stoi(out.port) < 1 ||
      std::stoi(out.port) > 65535) {
    throw UserError("--upstream '" + url + "': bad port '" + out.port + "'");
  }
  return out;
}

struct ProxyServer::Impl {
  explicit Impl(ProxyOptions options) : acceptor(ioc), retry(ioc) {
    shared = std::make_shared<Shared>();
    shared->upstream = parse_upstream_url(options.upstream);
    if (!options.make_cue) throw UserError("serve: no cue source configured");
    if (options.max_message_bytes == 0) throw UserError("--max-message-bytes: must be positive");
    if (!(options.upstream_timeout_s > 0.0)) throw UserError("--upstream-timeout: must be positive");
    shared->options = std::move(options);
    error_code ec;
    const auto address = asio::ip::make_address(shared->options.host, ec);
    if (ec) throw UserError("--host '" + shared->options.host + "': not an IP address");
    const tcp::endpoint endpoint(address, shared->options.port);
    acceptor.open(endpoint.protocol(), ec);
    if (!ec) acceptor.set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec) acceptor.bind(endpoint, ec);
    if (!ec) acceptor.listen(asio::socket_base::max_listen_connections, ec);
    if (ec) {
      throw UserError("cannot listen on " + shared->options.host + ":" +
                      std::to_string(shared->options.port) + ": " + ec.message());
    }
  }

  void accept() {
    acceptor.async_accept(asio::make_strand(ioc), [this](error_code ec, tcp::socket socket) {
      if (!acceptor.is_open()) return;
      if (ec) {
        std::fprintf(stderr, "gazeprompt serve: accept failed: %s\n", ec.message().c_str());
        retry.expires_after(std::chrono::milliseconds(50));
        retry.async_wait([this](error_code) { accept(); });
        return;
      }
      std::make_shared<Session>(std::move(socket), shared)->start();
      accept();
    });
  }

  asio::io_context ioc;
  tcp::acceptor acceptor;
  asio::steady_timer retry;
  std::shared_ptr<Shared> shared;
};

ProxyServer::ProxyServer(ProxyOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}

ProxyServer::~ProxyServer() { stop(); }

unsigned short ProxyServer::port() const { return impl_->acceptor.local_endpoint().port(); }

const ProxyStats& ProxyServer::stats() const { return impl_->shared->stats; }

void ProxyServer::run(bool handle_signals) {
  std::optional<asio::signal_set> signals;
  if (handle_signals) {
    signals.emplace(impl_->ioc, SIGINT, SIGTERM);
    signals->async_wait([this](error_code ec, int) {
      if (!ec) stop();
    });
  }
  impl_->accept();
  int n = impl_->shared->options.threads;
  if (n <= 0) n = std::max(2, static_cast<int>(std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (int i = 1; i < n; ++i) pool.emplace_back([this] { impl_->ioc.run(); });
  impl_->ioc.run();
  for (auto& t : pool) t.join();
}

void ProxyServer::stop() { impl_->ioc.stop(); }

}  // namespace gp::serve
