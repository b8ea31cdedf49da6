#include "prompt/cue_check_serve.h"

#include <atomic>
#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cmath>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "core/crosshair.h"
#include "core/cue.h"
#include "core/error.h"
#include "io/lerobot.h"
#include "model/device.h"
#include "prompt/export.h"
#include "serve/msgpack_numpy.h"
#include "serve/proxy.h"
#ifdef GP_HAVE_RUNTIME
#include "core/cue_stream.h"
#include "runtime/cue_factory.h"
#endif

namespace gp::prompt {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

constexpr const char* kHeadKey = "images/cam_high";

std::string pack_empty_map() {
  msgpack::sbuffer b;
  msgpack::packer<msgpack::sbuffer> pk(b);
  pk.pack_map(0);
  return std::string(b.data(), b.size());
}

std::string pack_zero_actions() {
  msgpack::sbuffer b;
  msgpack::packer<msgpack::sbuffer> pk(b);
  pk.pack_map(1);
  pk.pack(std::string_view("actions"));
  const std::vector<float> zeros(14, 0.0f);
  const std::int64_t shape[2] = {1, 14};
  serve::pack_ndarray(pk, "<f4", shape, zeros.data(), zeros.size() * sizeof(float));
  return std::string(b.data(), b.size());
}

// An openpi-protocol policy server that keeps every request frame (one connection at a time).
class RecordingUpstream {
 public:
  RecordingUpstream() : acceptor_(ioc_, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0)) {
    port_ = acceptor_.local_endpoint().port();
    thread_ = std::thread([this] { loop(); });
  }
  ~RecordingUpstream() {
    stop_ = true;
    asio::io_context io;
    tcp::socket poke(io);
    beast::error_code ec;
    poke.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port_), ec);
    thread_.join();
  }
  unsigned short port() const { return port_; }
  std::vector<std::string> take() {
    std::lock_guard<std::mutex> lock(m_);
    return std::move(frames_);
  }

 private:
  void loop() {
    while (!stop_) {
      tcp::socket sock(ioc_);
      beast::error_code ec;
      acceptor_.accept(sock, ec);
      if (ec || stop_) continue;
      serve_one(std::move(sock));
    }
  }
  void serve_one(tcp::socket sock) {
    beast::error_code ec;
    sock.set_option(tcp::no_delay(true), ec);
    websocket::stream<tcp::socket> ws(std::move(sock));
    websocket::permessage_deflate pmd;
    pmd.server_enable = false;
    ws.set_option(pmd);
    ws.read_message_max(0);
    ws.accept(ec);
    if (ec) return;
    ws.binary(true);
    ws.write(asio::buffer(metadata_), ec);
    while (!ec) {
      beast::flat_buffer b;
      ws.read(b, ec);
      if (ec) return;
      {
        std::lock_guard<std::mutex> lock(m_);
        frames_.push_back(beast::buffers_to_string(b.data()));
      }
      ws.write(asio::buffer(reply_), ec);
    }
  }

  asio::io_context ioc_;
  tcp::acceptor acceptor_;
  unsigned short port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::mutex m_;
  std::vector<std::string> frames_;
  const std::string metadata_ = pack_empty_map();
  const std::string reply_ = pack_zero_actions();
};

// The robot side: a blocking openpi client.
class Client {
 public:
  explicit Client(unsigned short port) : ws_(ioc_) {
    try {
      ws_.next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
      // Without it Nagle's algorithm holds a frame's tail for the delayed ACK (40 ms on Linux),
      // and the proxy's arrival-time clock, which the kalman-future cue runs on, jitters by that.
      ws_.next_layer().set_option(tcp::no_delay(true));
      websocket::permessage_deflate pmd;
      pmd.client_enable = false;
      ws_.set_option(pmd);
      ws_.read_message_max(0);
      ws_.handshake("127.0.0.1:" + std::to_string(port), "/");
      beast::flat_buffer b;
      ws_.read(b);  // metadata
      ws_.binary(true);
    } catch (const boost::system::system_error& e) {
      throw UserError("cue-check: connecting to the serve proxy on port " + std::to_string(port) + ": " +
                      e.what());
    }
  }
  ~Client() {
    beast::error_code ec;
    ws_.close(websocket::close_code::normal, ec);
  }
  std::string request(const std::string& frame) {
    beast::flat_buffer b;
    try {
      ws_.write(asio::buffer(frame));
      ws_.read(b);
    } catch (const boost::system::system_error& e) {
      throw UserError(std::string("cue-check: request through the serve proxy: ") + e.what());
    }
    std::string out = beast::buffers_to_string(b.data());
    if (ws_.got_text()) throw UserError("cue-check: the serve proxy answered with an error: " + out);
    return out;
  }

 private:
  asio::io_context ioc_;
  websocket::stream<tcp::socket> ws_;
};

std::string pack_request(const ImageRGB8& head, const std::string& prompt) {
  const std::size_t plane = static_cast<std::size_t>(head.width) * head.height;
  std::vector<std::uint8_t> chw(3 * plane);
  for (std::size_t i = 0; i < plane; ++i)
    for (int c = 0; c < 3; ++c) chw[c * plane + i] = head.data[3 * i + c];
  msgpack::sbuffer b;
  msgpack::packer<msgpack::sbuffer> pk(b);
  pk.pack_map(3);
  pk.pack(std::string_view("images"));
  pk.pack_map(1);
  pk.pack(std::string_view("cam_high"));
  const std::int64_t shape[3] = {3, head.height, head.width};
  serve::pack_ndarray(pk, "|u1", shape, chw.data(), chw.size());
  pk.pack(std::string_view("state"));
  const std::vector<float> state(14, 0.0f);
  const std::int64_t sshape[1] = {14};
  serve::pack_ndarray(pk, "<f4", sshape, state.data(), state.size() * sizeof(float));
  pk.pack(std::string_view("prompt"));
  pk.pack(std::string_view(prompt));
  return std::string(b.data(), b.size());
}

// The reply's gazeprompt.gaze point (nullopt for nil).
std::optional<Vec2> reply_point(const std::string& reply) {
  const serve::Frame f = serve::unpack_frame(reply.data(), reply.size(), "serve reply");
  const msgpack::object* gp = serve::find_path(f.root(), "gazeprompt");
  if (gp == nullptr) throw UserError("cue-check: the serve reply has no 'gazeprompt' key");
  const msgpack::object* g = serve::find_path(*gp, "gaze");
  if (g == nullptr) throw UserError("cue-check: the serve reply's gazeprompt has no 'gaze'");
  if (g->type == msgpack::type::NIL) return std::nullopt;
  if (g->type != msgpack::type::ARRAY || g->via.array.size != 2)
    throw UserError("cue-check: the serve reply's gazeprompt.gaze is not [x, y]");
  return Vec2{g->via.array.ptr[0].as<double>(), g->via.array.ptr[1].as<double>()};
}

// The head image of a request the upstream received, as HWC RGB.
ImageRGB8 received_head(const std::string& frame, int width, int height) {
  const serve::Frame f = serve::unpack_frame(frame.data(), frame.size(), "forwarded request");
  const msgpack::object* head = serve::find_path(f.root(), kHeadKey);
  if (head == nullptr) throw UserError("cue-check: the forwarded request has no head image");
  const serve::NdArrayView v = serve::as_ndarray(*head, kHeadKey);
  const std::size_t plane = static_cast<std::size_t>(width) * height;
  if (v.size != 3 * plane) throw UserError("cue-check: the forwarded head image changed size");
  ImageRGB8 img(width, height);
  for (std::size_t i = 0; i < plane; ++i)
    for (int c = 0; c < 3; ++c) img.data[3 * i + c] = v.data[c * plane + i];
  return img;
}

int pixel_diff(const ImageRGB8& a, const ImageRGB8& b, std::size_t i) {
  int d = 0;
  for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(int(a.data[3 * i + c]) - int(b.data[3 * i + c])));
  return d;
}

// Where a crosshair is in `drawn`: the centroid of the pixels that are more cyan (min(G, B) - R)
// than in `plain` by more than `threshold`. Cyan gain rather than any difference, and unweighted,
// so the scene under the crosshair (and a lossy codec's noise) moves the estimate little.
std::optional<Vec2> crosshair_centroid(const ImageRGB8& drawn, const ImageRGB8& plain, int threshold) {
  auto cyan = [](const ImageRGB8& img, std::size_t i) {
    const int r = img.data[3 * i], g = img.data[3 * i + 1], b = img.data[3 * i + 2];
    return std::min(g, b) - r;
  };
  double sx = 0.0, sy = 0.0, sw = 0.0;
  for (int y = 0; y < drawn.height; ++y)
    for (int x = 0; x < drawn.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * drawn.width + x;
      const int gain = cyan(drawn, i) - cyan(plain, i);
      if (gain <= threshold) continue;
      sx += x + 0.5;
      sy += y + 0.5;
      sw += 1.0;
    }
  if (sw == 0.0) return std::nullopt;
  return Vec2{sx / sw, sy / sw};
}

std::vector<ImageRGB8> decode_head(const io::LeRobotDataset& ds, std::int64_t ep, const std::string& key,
                                   std::size_t n) {
  std::vector<ImageRGB8> frames;
  auto reader = ds.open_video(ep, key);
  ImageRGB8 img;
  while (frames.size() < n && reader->next(img)) frames.push_back(img);
  if (frames.size() != n)
    throw UserError(ds.root().string() + ": episode " + std::to_string(ep) + " decoded " +
                    std::to_string(frames.size()) + " head frames, expected " + std::to_string(n));
  return frames;
}

}  // namespace

ServeCueCheckResult serve_cue_check(const std::filesystem::path& exported, const ServeCueCheckOptions& o) {
  const CueSidecar side = read_cue_sidecar(exported);
  if (!o.cue.empty() && o.cue != side.cue)
    throw UserError(exported.string() + ": exported with --cue " + side.cue + ", not " + o.cue);
  const bool gaze = side.cue == "gaze";
  if (gaze && o.predictor_run.empty())
    throw UserError(exported.string() +
                    ": a --cue gaze export holds recorded gaze; checking the served gaze cue needs "
                    "a predictor run (--predictor RUN)");
#ifndef GP_HAVE_RUNTIME
  if (gaze || o.background)
    throw UserError("cue-check: this build has no gp_runtime (gaze cue, background worker)");
#endif
  const io::LeRobotDataset src = io::LeRobotDataset::open(o.source.empty() ? side.source : o.source);
  const io::LeRobotDataset out = io::LeRobotDataset::open(exported);
  const double fps = o.fps > 0.0 ? o.fps : static_cast<double>(src.fps());
  ServeCueCheckResult r;
  r.cue = side.cue;
  r.lag = o.background ? 1 : 0;
  CueOptions co;
  co.horizon_s = side.horizon_s;
#ifdef GP_HAVE_RUNTIME
  std::function<std::unique_ptr<CueSource>()> gaze_factory;
  std::shared_ptr<model::PredictorRun> offline_run;
  if (gaze) {
    gaze_factory = runtime::make_cue_factory("gaze", co, o.predictor_run, o.device, o.background);
    offline_run = std::make_shared<model::PredictorRun>(
        model::load_predictor_run(o.predictor_run, gp::model::parse_device(o.device)));
  }
#endif
  // Points equal up to float rounding count as equal for the predictor (its convolutions may
  // round differently on the worker thread); position cues must agree exactly.
  const double match_px = gaze ? 1e-3 : 0.0;
  RecordingUpstream upstream;
  double diff_sum = 0.0;
  std::int64_t diff_n = 0;
  for (std::size_t k = 0; k < side.episode_index.size(); ++k) {
    const std::int64_t ep = side.episode_index[k];
    const io::EpisodeMeta& meta = src.episode(ep);
    const std::string task = meta.tasks.empty() ? "" : meta.tasks.front();
    std::size_t n = side.points[k].size();
    if (static_cast<std::int64_t>(n) != meta.length)
      throw UserError(exported.string() + ": sidecar has " + std::to_string(n) + " points for episode " +
                      std::to_string(ep) + ", the source has " + std::to_string(meta.length) + " frames");
    if (o.max_frames > 0) n = std::min<std::size_t>(n, static_cast<std::size_t>(o.max_frames));
    const std::vector<ImageRGB8> plain = decode_head(src, ep, side.head_key, n);
    std::vector<ImageRGB8> marked;
    if (!gaze) marked = decode_head(out, ep, side.head_key, n);
    // Offline points.
    std::vector<std::optional<Vec2>> offline(n);
    if (gaze) {
#ifdef GP_HAVE_RUNTIME
      CueStream cue(runtime::make_cue("gaze", co, offline_run));
      cue.set_instruction(task);
      cue.begin_episode(0.0);
      const io::Column ts = src.read_column(ep, "timestamp");
      for (std::size_t i = 0; i < n; ++i)
        offline[i] = cue.cue(plain[i].view(), ts.at(static_cast<std::int64_t>(i))).point;
#endif
    } else {
      for (std::size_t i = 0; i < n; ++i) offline[i] = side.points[k][i];
    }
    // Online: a proxy of its own per episode (the random cue's seed is seed + episode_index).
    serve::ProxyOptions po;
    po.upstream = "ws://127.0.0.1:" + std::to_string(upstream.port());
    po.port = 0;
    po.threads = 2;
    po.upstream_timeout_s = o.upstream_timeout_s;
    po.processor.head_key = kHeadKey;
    po.processor.layout = serve::ImageLayout::kChw;
    po.processor.episode_gap_s = 0.0;
    if (gaze) {
#ifdef GP_HAVE_RUNTIME
      po.make_cue = gaze_factory;
#endif
    } else {
      CueOptions eo = co;
      eo.seed = side.seed + static_cast<unsigned long long>(ep);
#ifdef GP_HAVE_RUNTIME
      po.make_cue = runtime::make_cue_factory(side.cue, eo, "", o.device, o.background);
#else
      po.make_cue = [side, eo] { return make_position_cue(side.cue, eo); };
#endif
    }
    serve::ProxyServer proxy(po);
    std::thread server([&proxy] { proxy.run(false); });
    std::vector<std::optional<Vec2>> online(n);
    std::vector<double> sent_s(n);  // send times since the episode's first request
    std::vector<std::string> received;
    try {
      Client client(proxy.port());
      const auto t0 = std::chrono::steady_clock::now();
      for (std::size_t i = 0; i < n; ++i) {
        std::this_thread::sleep_until(t0 + std::chrono::duration<double>(static_cast<double>(i) / fps));
        const std::string request = pack_request(plain[i], task);
        sent_s[i] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        online[i] = reply_point(client.request(request));
      }
    } catch (...) {
      proxy.stop();
      server.join();
      throw;
    }
    proxy.stop();
    server.join();
    received = upstream.take();
    if (received.size() != n)
      throw UserError("cue-check: the upstream received " + std::to_string(received.size()) + " of " +
                      std::to_string(n) + " requests of episode " + std::to_string(ep));
    // A time-dependent cue re-run offline on the client's clock: what the proxy's arrival-time
    // clock should give up to the send-to-arrival latency.
    std::vector<std::optional<Vec2>> client_clock(n);
    if (side.cue == "kalman-future") {
      CueStream cue(make_position_cue(side.cue, co));
      cue.begin_episode(sent_s[0]);
      for (std::size_t i = 0; i < n; ++i) client_clock[i] = cue.cue(plain[i].view(), sent_s[i]).point;
    }
    r.requests += static_cast<std::int64_t>(n);
    if (online[0] && r.lag > 0) ++r.first_request_cues;
    for (std::size_t i = 0; i < n; ++i) {
      const ImageRGB8 got = received_head(received[i], plain[i].width, plain[i].height);
      // Nothing outside the crosshair's box may change.
      PixelRect box;
      if (online[i]) box = crosshair_bbox(got.width, got.height, *online[i]);
      for (int y = 0; y < got.height; ++y)
        for (int x = 0; x < got.width; ++x) {
          if (x >= box.x0 && x < box.x1 && y >= box.y0 && y < box.y1) continue;
          r.max_outside_diff = std::max(
              r.max_outside_diff, pixel_diff(got, plain[i], static_cast<std::size_t>(y) * got.width + x));
        }
      if (i < static_cast<std::size_t>(r.lag)) continue;
      const std::size_t j = i - static_cast<std::size_t>(r.lag);
      ++r.compared;
      const bool off_drawn = offline[j] && crosshair_center_valid(got.width, got.height, *offline[j]);
      if (online[i]) ++r.online_cues;
      if (off_drawn) ++r.offline_cues;
      if (online[i].has_value() != off_drawn) {
        ++r.presence_mismatch;
        continue;
      }
      if (!online[i]) continue;
      const double d = std::hypot(online[i]->x - offline[j]->x, online[i]->y - offline[j]->y);
      r.max_point_diff_px = std::max(r.max_point_diff_px, d);
      diff_sum += d;
      ++diff_n;
      if (client_clock[j]) {
        r.max_point_diff_client_clock_px =
            std::max(r.max_point_diff_client_clock_px,
                     std::hypot(online[i]->x - client_clock[j]->x, online[i]->y - client_clock[j]->y));
      }
      const auto dist = [&](std::size_t m) {
        return std::hypot(online[i]->x - offline[m]->x, online[i]->y - offline[m]->y);
      };
      if (d > match_px) {
        bool older = false;
        for (std::size_t back = 1; back <= 3 && back <= j; ++back)
          older = older || (offline[j - back] && dist(j - back) <= match_px);
        if (older) {
          ++r.stale;
        } else {
          ++r.point_mismatch;
        }
      }
      {
        // The online image is exactly the source frame with the crosshair at the reported point.
        ImageRGB8 expect = plain[i];
        draw_crosshair(expect.view(), *online[i]);
        ++r.rendered_compared;
        for (std::size_t p = 0; p < static_cast<std::size_t>(got.width) * got.height; ++p)
          r.max_render_diff = std::max(r.max_render_diff, pixel_diff(got, expect, p));
      }
      const auto c_online = crosshair_centroid(got, plain[i], o.pixel_threshold);
      if (!gaze) {
        const auto c_export = crosshair_centroid(marked[j], plain[j], o.pixel_threshold);
        if (c_online && c_export) {
          ++r.crosshairs_located;
          r.max_crosshair_shift_px = std::max(
              r.max_crosshair_shift_px, std::hypot(c_online->x - c_export->x, c_online->y - c_export->y));
        }
      } else if (c_online) {
        ++r.crosshairs_located;
      }
    }
    ++r.episodes;
  }
  r.mean_point_diff_px = diff_n ? diff_sum / static_cast<double>(diff_n) : 0.0;
  return r;
}

}  // namespace gp::prompt
