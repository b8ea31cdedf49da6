// `gazeprompt bench serve`: what the proxy adds to a policy round trip.
//
// In one process: a minimal openpi-style upstream (Beast, thread per connection, metadata frame
// then a fixed {"actions": [10, 8] f4, "policy_timing": {...}} reply per request), the proxy
// (serve/proxy.h) in front of it, and a synchronous websocket client sending openpi observation
// frames with three 224x224x3 uint8 images. Round trips are timed directly against the
// upstream and through the proxy, interleaved in blocks, in the same run.
//   serve/roundtrip_direct          client -> upstream
//   serve/roundtrip_proxy_<cue>     client -> proxy -> upstream, per cue (none, random), the
//                                   proxy's default (cut-through: --cue none forwards the
//                                   request while it arrives)
//   serve/roundtrip_proxy_<cue>_store_and_forward   the same with ProxyOptions::cut_through off
//                                   (each request received whole, then forwarded)
//   serve/process_request_<cue>     the proxy's per-request transform alone (no sockets)
// Args: [requests per mode (default 400)] [threads=N: the proxy's I/O threads (default 2)]
// GCC 12 reports -Wnull-dereference inside Asio's scheduler after inlining (not this code).
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <algorithm>
#include <atomic>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <random>
#include <thread>

#include "bench/harness.h"
#include "serve/msgpack_numpy.h"
#include "serve/processor.h"
#include "serve/proxy.h"

namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

std::string packed_reply() {
  msgpack::sbuffer buf;
  msgpack::packer<msgpack::sbuffer> pk(buf);
  const std::vector<float> actions(10 * 8, 0.5f);
  const std::vector<std::int64_t> shape = {10, 8};
  pk.pack_map(2);
  pk.pack(std::string("actions"));
  gp::serve::pack_ndarray(pk, "<f4", shape, actions.data(), actions.size() * 4);
  pk.pack(std::string("policy_timing"));
  pk.pack_map(1);
  pk.pack(std::string("infer_ms"));
  pk.pack(0.0);
  return std::string(buf.data(), buf.size());
}

std::string observation_frame() {
  std::mt19937 rng(1);
  std::vector<std::uint8_t> px(224 * 224 * 3);
  msgpack::sbuffer buf;
  msgpack::packer<msgpack::sbuffer> pk(buf);
  const std::vector<std::int64_t> shape = {224, 224, 3};
  const std::vector<std::int64_t> state_shape = {8};
  const std::vector<float> state(8, 0.1f);
  pk.pack_map(5);
  for (const char* key : {"observation/image", "observation/wrist_image", "observation/extra_image"}) {
    for (auto& p : px) p = static_cast<std::uint8_t>(rng());
    pk.pack(std::string(key));
    gp::serve::pack_ndarray(pk, "|u1", shape, px.data(), px.size());
  }
  pk.pack(std::string("observation/state"));
  gp::serve::pack_ndarray(pk, "<f4", state_shape, state.data(), state.size() * 4);
  pk.pack(std::string("prompt"));
  pk.pack(std::string("pick up the cup"));
  return std::string(buf.data(), buf.size());
}

// The upstream: accepts connections until the io_context stops; a thread per connection.
class Upstream {
 public:
  Upstream()
      : acceptor_(ioc_, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0)), reply_(packed_reply()) {
    thread_ = std::thread([this] { loop(); });
  }
  ~Upstream() {
    stop_ = true;  // a blocking accept() is not woken by close(); connect once to wake it
    asio::io_context ioc;
    tcp::socket wake(ioc);
    beast::error_code ec;
    wake.connect(acceptor_.local_endpoint(), ec);
    thread_.join();
    for (auto& t : sessions_) t.join();
  }
  unsigned short port() const { return acceptor_.local_endpoint().port(); }

 private:
  void loop() {
    for (;;) {
      beast::error_code ec;
      tcp::socket socket(ioc_);
      acceptor_.accept(socket, ec);
      if (ec || stop_) return;
      sessions_.emplace_back([this, s = std::move(socket)]() mutable { serve(std::move(s)); });
    }
  }
  void serve(tcp::socket socket) {
    beast::error_code ec;
    socket.set_option(tcp::no_delay(true), ec);
    websocket::stream<tcp::socket> ws(std::move(socket));
    ws.read_message_max(0);
    ws.accept(ec);
    if (ec) return;
    ws.binary(true);
    const char empty_map = '\x80';
    ws.write(asio::buffer(&empty_map, 1), ec);
    beast::flat_buffer buf;
    while (!ec) {
      ws.read(buf, ec);
      if (ec) break;
      buf.consume(buf.size());
      ws.write(asio::buffer(reply_), ec);
    }
  }

  asio::io_context ioc_;
  tcp::acceptor acceptor_;
  std::string reply_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::vector<std::thread> sessions_;
};

class Client {
 public:
  explicit Client(unsigned short port) : ws_(ioc_) {
    tcp::resolver resolver(ioc_);
    asio::connect(ws_.next_layer(), resolver.resolve("127.0.0.1", std::to_string(port)));
    ws_.next_layer().set_option(tcp::no_delay(true));
    ws_.read_message_max(0);
    ws_.write_buffer_bytes(256 * 1024);  // as the proxy's upstream side does
    ws_.handshake("127.0.0.1", "/");
    ws_.read(buf_);  // metadata
    buf_.consume(buf_.size());
    ws_.binary(true);
  }
  ~Client() {
    beast::error_code ec;
    ws_.close(websocket::close_code::normal, ec);
  }
  double round_trip_us(const std::string& frame) {
    const auto t0 = std::chrono::steady_clock::now();
    ws_.write(asio::buffer(frame));
    ws_.read(buf_);
    const auto t1 = std::chrono::steady_clock::now();
    buf_.consume(buf_.size());
    return std::chrono::duration<double, std::micro>(t1 - t0).count();
  }

 private:
  asio::io_context ioc_;
  websocket::stream<tcp::socket> ws_;
  beast::flat_buffer buf_;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void run_suite(gp::bench::Reporter& r, const std::vector<std::string>& args) {
  int requests = 400, proxy_threads = 2;
  for (const auto& a : args) {
    if (a.rfind("threads=", 0) == 0) {
      proxy_threads = std::stoi(a.substr(8));
    } else {
      requests = std::stoi(a);
    }
  }
  const std::string frame = observation_frame();
  Upstream upstream;

  for (const std::string cue : {"none", "random"}) {
    gp::serve::ProcessorOptions popts;
    popts.head_key = "observation/image";
    gp::serve::RequestProcessor proc(popts, gp::make_position_cue(cue));
    std::string scratch = frame;
    double t = 0.0;
    r.time_ns(
        "serve/process_request_" + cue,
        [&] {
          std::copy(frame.begin(), frame.end(), scratch.begin());
          gp::bench::do_not_optimize(proc.process_request(scratch.data(), scratch.size(), t += 0.01).drawn);
        },
        {{"frame_bytes", frame.size()}, {"note", "includes a 450 KB memcpy restoring the frame"}});
  }

  std::vector<double> direct;
  const std::vector<std::pair<std::string, bool>> modes = {
      {"none", true}, {"none", false}, {"random", true}, {"random", false}};
  for (const auto& [cue, cut_through] : modes) {
    gp::serve::ProxyOptions o;
    o.cut_through = cut_through;
    o.upstream = "ws://127.0.0.1:" + std::to_string(upstream.port());
    o.port = 0;
    o.threads = proxy_threads;
    o.processor.head_key = "observation/image";
    o.make_cue = [cue = cue] { return gp::make_position_cue(cue); };
    gp::serve::ProxyServer proxy(std::move(o));
    std::thread server([&] { proxy.run(); });
    try {
      {
        Client to_upstream(upstream.port());
        Client to_proxy(proxy.port());
        for (int i = 0; i < 20; ++i) {  // warm-up
          to_upstream.round_trip_us(frame);
          to_proxy.round_trip_us(frame);
        }
        std::vector<double> via;
        const bool first = direct.empty();
        for (int done = 0; done < requests; done += 20) {
          for (int i = 0; i < 20; ++i) {
            const double d = to_upstream.round_trip_us(frame);
            if (first) direct.push_back(d);
          }
          for (int i = 0; i < 20; ++i) via.push_back(to_proxy.round_trip_us(frame));
        }
        if (first)
          r.record("serve/roundtrip_direct", "us", direct, {{"frame_bytes", frame.size()}, {"images", 3}});
        r.record("serve/roundtrip_proxy_" + cue + (cut_through ? "" : "_store_and_forward"), "us", via,
                 {{"frame_bytes", frame.size()},
                  {"images", 3},
                  {"added_us_median", median(via) - median(direct)},
                  {"proxy_threads", proxy_threads},
                  {"ratio_median", median(via) / median(direct)}});
      }
    } catch (...) {
      proxy.stop();
      server.join();
      throw;
    }
    proxy.stop();
    server.join();
  }
}

const bool registered = gp::bench::register_suite(
    "serve", "proxy round trip vs direct-to-upstream (three 224x224x3 images)", run_suite);

}  // namespace
