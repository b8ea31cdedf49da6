#include "closedloop/ws_client.h"

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <optional>

#include "serve/proxy.h"

namespace gp::closedloop {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

struct WsClient::Impl {
  std::string url;
  std::chrono::milliseconds timeout;
  asio::io_context ioc;
  websocket::stream<beast::tcp_stream> ws{ioc};
  beast::flat_buffer buffer;
  std::string metadata;
  bool open = false;

  // Runs the io_context until `done` or the timeout; a timed-out operation is cancelled.
  void wait(const bool& done, const std::string& stage) {
    ioc.restart();
    ioc.run_for(timeout);
    if (!done) {
      beast::get_lowest_layer(ws).cancel();
      ioc.restart();
      ioc.run();
      open = false;
      throw UserError(url + ": " + stage + ": no answer within " +
                      std::to_string(timeout.count() / 1000.0).substr(0, 5) + " s");
    }
  }

  std::string read_frame(const std::string& stage) {
    bool done = false;
    beast::error_code ec;
    buffer.clear();
    ws.async_read(buffer, [&](beast::error_code e, std::size_t) {
      ec = e;
      done = true;
    });
    wait(done, stage);
    if (ec) {
      open = false;
      throw UserError(url + ": " + stage + ": " + ec.message());
    }
    std::string out = beast::buffers_to_string(buffer.data());
    if (ws.got_text()) throw ServerError(url + ": the server answered with an error: " + out);
    return out;
  }
};

WsClient::WsClient(const std::string& url, double timeout_s) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.url = url;
  m.timeout = std::chrono::milliseconds(static_cast<long long>(timeout_s * 1000.0));
  const serve::UpstreamUrl u = serve::parse_upstream_url(url);
  tcp::resolver resolver(m.ioc);
  beast::error_code ec;
  const auto results = resolver.resolve(u.host, u.port, ec);
  if (ec) throw UserError(url + ": cannot resolve " + u.host + ": " + ec.message());
  bool done = false;
  beast::get_lowest_layer(m.ws).async_connect(results, [&](beast::error_code e, const tcp::endpoint&) {
    ec = e;
    done = true;
  });
  m.wait(done, "connect");
  if (ec) throw UserError(url + ": cannot connect: " + ec.message());
  beast::get_lowest_layer(m.ws).socket().set_option(tcp::no_delay(true), ec);
  websocket::permessage_deflate pmd;
  pmd.client_enable = false;
  m.ws.set_option(pmd);
  m.ws.read_message_max(0);
  done = false;
  m.ws.async_handshake(u.host + ":" + u.port, u.target, [&](beast::error_code e) {
    ec = e;
    done = true;
  });
  m.wait(done, "websocket handshake");
  if (ec) throw UserError(url + ": websocket handshake failed: " + ec.message());
  m.open = true;
  m.ws.binary(true);
  m.metadata = m.read_frame("metadata frame");
}

WsClient::~WsClient() { close(); }

const std::string& WsClient::metadata() const { return impl_->metadata; }

std::string WsClient::request(std::string_view frame) {
  Impl& m = *impl_;
  if (!m.open) throw UserError(m.url + ": connection is closed");
  bool done = false;
  beast::error_code ec;
  m.ws.binary(true);
  m.ws.async_write(asio::buffer(frame.data(), frame.size()), [&](beast::error_code e, std::size_t) {
    ec = e;
    done = true;
  });
  m.wait(done, "sending a request");
  if (ec) {
    m.open = false;
    throw UserError(m.url + ": sending a request: " + ec.message());
  }
  return m.read_frame("waiting for the reply");
}

void WsClient::close() {
  Impl& m = *impl_;
  if (!m.open) return;
  m.open = false;
  bool done = false;
  m.ws.async_close(websocket::close_code::normal, [&](beast::error_code) { done = true; });
  m.ioc.restart();
  m.ioc.run_for(std::chrono::milliseconds(500));
  if (!done) {
    beast::get_lowest_layer(m.ws).cancel();
    m.ioc.restart();
    m.ioc.run();
  }
}

}  // namespace gp::closedloop
