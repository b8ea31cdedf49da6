#include "closedloop/policy_server.h"

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <list>
#include <mutex>
#include <optional>
#include <thread>

#include "core/error.h"
#include "serve/msgpack_numpy.h"

namespace gp::closedloop {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

namespace {

void pack_json(msgpack::packer<msgpack::sbuffer>& pk, const nlohmann::json& j) {
  if (j.is_object()) {
    pk.pack_map(static_cast<std::uint32_t>(j.size()));
    for (const auto& [k, v] : j.items()) {
      pk.pack(k);
      pack_json(pk, v);
    }
  } else if (j.is_array()) {
    pk.pack_array(static_cast<std::uint32_t>(j.size()));
    for (const auto& v : j) pack_json(pk, v);
  } else if (j.is_string()) {
    pk.pack(j.get<std::string>());
  } else if (j.is_boolean()) {
    pk.pack(j.get<bool>());
  } else if (j.is_number_unsigned()) {
    pk.pack(j.get<std::uint64_t>());
  } else if (j.is_number_integer()) {
    pk.pack(j.get<std::int64_t>());
  } else if (j.is_number_float()) {
    pk.pack(j.get<double>());
  } else {
    pk.pack_nil();
  }
}

}  // namespace

std::string pack_action_reply(const ActionChunk& chunk, double infer_ms) {
  GP_CHECK(static_cast<std::size_t>(chunk.horizon) * chunk.dim == chunk.values.size(), "action chunk size");
  msgpack::sbuffer buf;
  msgpack::packer<msgpack::sbuffer> pk(buf);
  pk.pack_map(2);
  pk.pack("actions");
  const std::int64_t shape[2] = {chunk.horizon, chunk.dim};
  serve::pack_ndarray(pk, "<f4", shape, chunk.values.data(), chunk.values.size() * sizeof(float));
  pk.pack("server_timing");
  pk.pack_map(1);
  pk.pack("infer_ms");
  pk.pack(infer_ms);
  return std::string(buf.data(), buf.size());
}

struct PolicyServer::Impl {
  PolicyServerOptions opt;
  asio::io_context ioc;
  tcp::acceptor acceptor{ioc};
  PolicyServerStats stats;
  std::mutex mu;
  std::list<std::pair<std::thread, std::shared_ptr<tcp::socket>>> conns;
  std::atomic<bool> stopping{false};

  void accept() {
    auto sock = std::make_shared<tcp::socket>(ioc);
    acceptor.async_accept(*sock, [this, sock](beast::error_code ec) {
      if (ec) {
        if (!stopping) accept();
        return;
      }
      std::lock_guard<std::mutex> lock(mu);
      reap();
      conns.emplace_back(std::thread([this, sock] { serve(sock); }), sock);
      accept();
    });
  }

  // Joins connection threads that have finished (their socket is closed).
  void reap() {
    for (auto it = conns.begin(); it != conns.end();) {
      if (!it->second->is_open() && it->first.joinable()) {
        it->first.join();
        it = conns.erase(it);
      } else {
        ++it;
      }
    }
  }

  void serve(std::shared_ptr<tcp::socket> sock) {
    beast::error_code ec;
    try {
      sock->set_option(tcp::no_delay(true), ec);
      beast::flat_buffer buffer;
      http::request<http::string_body> req;
      http::read(*sock, buffer, req, ec);
      if (ec) {
        sock->close(ec);
        return;
      }
      if (req.target() == "/healthz" || !websocket::is_upgrade(req)) {
        const bool health = req.target() == "/healthz";
        http::response<http::string_body> res(health ? http::status::ok : http::status::upgrade_required,
                                              req.version());
        res.set(http::field::content_type, "text/plain; charset=utf-8");
        res.keep_alive(false);
        res.body() = health ? "OK\n" : "gazeprompt policy-serve: this is an openpi websocket endpoint\n";
        res.prepare_payload();
        http::write(*sock, res, ec);
        sock->shutdown(tcp::socket::shutdown_both, ec);
        sock->close(ec);
        return;
      }
      websocket::stream<tcp::socket&> ws(*sock);
      websocket::permessage_deflate pmd;
      pmd.server_enable = false;
      ws.set_option(pmd);
      ws.read_message_max(0);
      ws.accept(req, ec);
      if (ec) {
        sock->close(ec);
        return;
      }
      stats.connections.fetch_add(1);
      std::unique_ptr<Policy> policy = opt.make_policy();
      {
        msgpack::sbuffer buf;
        msgpack::packer<msgpack::sbuffer> pk(buf);
        pack_json(pk, policy->metadata());
        ws.binary(true);
        ws.write(asio::buffer(buf.data(), buf.size()), ec);
        if (ec) {
          sock->close(ec);
          return;
        }
      }
      while (!stopping) {
        beast::flat_buffer frame;
        ws.read(frame, ec);
        if (ec) break;  // closed by the client (or stop())
        std::string reply;
        std::string error;
        try {
          if (ws.got_text())
            throw UserError("request: a text frame; openpi requests are binary msgpack frames");
          const std::string bytes = beast::buffers_to_string(frame.data());
          const auto t0 = std::chrono::steady_clock::now();
          const serve::Frame obs = serve::unpack_frame(bytes.data(), bytes.size(), "request");
          if (obs.root().type != msgpack::type::MAP) throw UserError("request: not a msgpack map");
          const ActionChunk chunk = policy->infer(obs.root());
          const double ms =
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
          reply = pack_action_reply(chunk, ms);
        } catch (const std::exception& e) {
          error = e.what();
        }
        if (!error.empty()) {
          stats.errors.fetch_add(1);
          std::fprintf(stderr, "gazeprompt policy-serve: %s\n", error.c_str());
          ws.text(true);
          ws.write(asio::buffer(error), ec);
          ws.close(websocket::close_reason(websocket::close_code::internal_error,
                                           "Internal server error. Error text in previous frame."),
                   ec);
          break;
        }
        ws.binary(true);
        ws.write(asio::buffer(reply), ec);
        if (ec) break;
        stats.requests.fetch_add(1);
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "gazeprompt policy-serve: connection ended: %s\n", e.what());
    }
    sock->close(ec);
  }
};

PolicyServer::PolicyServer(PolicyServerOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.opt = std::move(options);
  GP_CHECK(static_cast<bool>(m.opt.make_policy), "policy server without a policy");
  beast::error_code ec;
  const auto addr = asio::ip::make_address(m.opt.host, ec);
  if (ec) throw UserError("--host '" + m.opt.host + "': not an IP address");
  const tcp::endpoint ep(addr, m.opt.port);
  m.acceptor.open(ep.protocol(), ec);
  if (!ec) m.acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) m.acceptor.bind(ep, ec);
  if (!ec) m.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec)
    throw UserError("cannot listen on " + m.opt.host + ":" + std::to_string(m.opt.port) + ": " +
                    ec.message());
}

PolicyServer::~PolicyServer() { stop(); }

unsigned short PolicyServer::port() const { return impl_->acceptor.local_endpoint().port(); }

void PolicyServer::run(bool handle_signals) {
  Impl& m = *impl_;
  std::optional<asio::signal_set> signals;
  if (handle_signals) {
    signals.emplace(m.ioc, SIGINT, SIGTERM);
    signals->async_wait([this](beast::error_code, int) { stop(); });
  }
  m.accept();
  m.ioc.run();
  std::list<std::pair<std::thread, std::shared_ptr<tcp::socket>>> conns;
  {
    std::lock_guard<std::mutex> lock(m.mu);
    conns.swap(m.conns);
  }
  for (auto& [t, sock] : conns) {
    beast::error_code ec;
    sock->shutdown(tcp::socket::shutdown_both, ec);
    if (t.joinable()) t.join();
  }
}

void PolicyServer::stop() {
  Impl& m = *impl_;
  if (m.stopping.exchange(true)) return;
  m.ioc.stop();  // run() shuts the connections down and joins them
}

const PolicyServerStats& PolicyServer::stats() const { return impl_->stats; }

}  // namespace gp::closedloop
