#include "io/video.h"

#include <pthread.h>
#include <sched.h>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <system_error>
#include <vector>

#include "core/error.h"

namespace gp::io {

VideoCodec parse_video_codec(const std::string& name) {
  if (name == "av1") return VideoCodec::kAv1;
  if (name == "h264") return VideoCodec::kH264;
  throw UserError("--codec must be av1 or h264, got '" + name + "'");
}

namespace {

std::string av_error(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(code, buf, sizeof(buf));
  return buf;
}

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& what) {
  throw UserError(path.string() + ": " + what);
}

struct FormatCloser {
  void operator()(AVFormatContext* c) const { avformat_close_input(&c); }
};
struct CodecCloser {
  void operator()(AVCodecContext* c) const { avcodec_free_context(&c); }
};
struct FrameCloser {
  void operator()(AVFrame* f) const { av_frame_free(&f); }
};
struct PacketCloser {
  void operator()(AVPacket* p) const { av_packet_free(&p); }
};
struct SwsCloser {
  void operator()(SwsContext* s) const { sws_freeContext(s); }
};

// Library chatter off: errors reach callers as UserError. SVT-AV1 reads SVT_LOG (1 = errors).
void quiet_libraries() {
  static const bool done = [] {
    av_log_set_level(AV_LOG_FATAL);
    ::setenv("SVT_LOG", "1", 0);
    return true;
  }();
  (void)done;
}

std::unique_ptr<AVFormatContext, FormatCloser> open_input(const std::filesystem::path& path) {
  quiet_libraries();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) fail(path, "video file not found");
  AVFormatContext* raw = nullptr;
  int rc = avformat_open_input(&raw, path.c_str(), nullptr, nullptr);
  if (rc < 0) fail(path, "cannot open video: " + av_error(rc));
  std::unique_ptr<AVFormatContext, FormatCloser> fmt(raw);
  rc = avformat_find_stream_info(fmt.get(), nullptr);
  if (rc < 0) fail(path, "cannot read video stream info: " + av_error(rc));
  return fmt;
}

int find_video_stream(AVFormatContext* fmt, const std::filesystem::path& path) {
  int idx = av_find_best_stream(fmt, AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
  if (idx < 0) fail(path, "no video stream");
  return idx;
}

double stream_fps(const AVStream* st) {
  AVRational r = st->avg_frame_rate.num > 0 ? st->avg_frame_rate : st->r_frame_rate;
  return r.num > 0 && r.den > 0 ? av_q2d(r) : 0.0;
}

}  // namespace

VideoProbe probe_video(const std::filesystem::path& path) {
  auto fmt = open_input(path);
  int idx = find_video_stream(fmt.get(), path);
  const AVStream* st = fmt->streams[idx];
  VideoProbe p;
  p.width = st->codecpar->width;
  p.height = st->codecpar->height;
  p.codec = avcodec_get_name(st->codecpar->codec_id);
  const char* pf = av_get_pix_fmt_name(static_cast<AVPixelFormat>(st->codecpar->format));
  p.pix_fmt = pf ? pf : "";
  p.fps = stream_fps(st);
  if (st->duration != AV_NOPTS_VALUE && st->duration > 0) {
    p.duration_s = st->duration * av_q2d(st->time_base);
  } else if (fmt->duration != AV_NOPTS_VALUE) {
    p.duration_s = static_cast<double>(fmt->duration) / AV_TIME_BASE;
  }
  p.frames = st->nb_frames;
  for (unsigned i = 0; i < fmt->nb_streams; ++i) {
    if (fmt->streams[i]->codecpar->codec_type == AVMEDIA_TYPE_AUDIO) p.has_audio = true;
  }
  return p;
}

// ---------------------------------------------------------------------------------------------
struct VideoDecoder::Impl {
  std::filesystem::path path;
  std::unique_ptr<AVFormatContext, FormatCloser> fmt;
  std::unique_ptr<AVCodecContext, CodecCloser> dec;
  std::unique_ptr<AVFrame, FrameCloser> frame{av_frame_alloc()};
  std::unique_ptr<AVPacket, PacketCloser> packet{av_packet_alloc()};
  std::unique_ptr<SwsContext, SwsCloser> sws;
  int stream = -1;
  AVRational time_base{1, 1};
  std::int64_t start_pts = 0;
  double fps = 0.0;
  double window_start = -1e300;
  double window_end = 1e300;
  double last_pts = 0.0;
  bool eof_sent = false;
  bool done = false;

  // Next decoded frame of the stream (any pts), or false at the end of the file.
  bool decode_one() {
    while (true) {
      int rc = avcodec_receive_frame(dec.get(), frame.get());
      if (rc == 0) return true;
      if (rc == AVERROR_EOF) return false;
      if (rc != AVERROR(EAGAIN)) fail(path, "video decode error: " + av_error(rc));
      if (eof_sent) return false;
      rc = av_read_frame(fmt.get(), packet.get());
      if (rc == AVERROR_EOF) {
        avcodec_send_packet(dec.get(), nullptr);
        eof_sent = true;
        continue;
      }
      if (rc < 0) fail(path, "video read error (truncated or corrupt file?): " + av_error(rc));
      if (packet->stream_index == stream) {
        rc = avcodec_send_packet(dec.get(), packet.get());
        av_packet_unref(packet.get());
        if (rc < 0 && rc != AVERROR(EAGAIN)) fail(path, "corrupt video packet: " + av_error(rc));
      } else {
        av_packet_unref(packet.get());
      }
    }
  }

  double frame_time() const {
    std::int64_t ts =
        frame->best_effort_timestamp != AV_NOPTS_VALUE ? frame->best_effort_timestamp : frame->pts;
    if (ts == AV_NOPTS_VALUE) return 0.0;
    return static_cast<double>(ts - start_pts) * av_q2d(time_base);
  }

  void to_rgb(ImageRGB8& out) {
    const int w = frame->width, h = frame->height;
    if (w <= 0 || h <= 0) fail(path, "decoded frame has no size");
    if (out.width != w || out.height != h || out.data.size() != static_cast<std::size_t>(w) * h * 3) {
      out = ImageRGB8(w, h);
    }
    sws.reset(sws_getCachedContext(sws.release(), w, h, static_cast<AVPixelFormat>(frame->format), w, h,
                                   AV_PIX_FMT_RGB24, SWS_BILINEAR, nullptr, nullptr, nullptr));
    if (!sws) fail(path, "cannot convert pixel format to RGB24");
    std::uint8_t* dst[4] = {out.data.data(), nullptr, nullptr, nullptr};
    int dst_stride[4] = {3 * w, 0, 0, 0};
    sws_scale(sws.get(), frame->data, frame->linesize, 0, h, dst, dst_stride);
  }
};

VideoDecoder::VideoDecoder(const std::filesystem::path& path, std::optional<double> start_s,
                           std::optional<double> end_s, int threads)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.path = path;
  d.fmt = open_input(path);
  d.stream = find_video_stream(d.fmt.get(), path);
  AVStream* st = d.fmt->streams[d.stream];
  d.time_base = st->time_base;
  d.start_pts = st->start_time != AV_NOPTS_VALUE ? st->start_time : 0;
  d.fps = stream_fps(st);
  quiet_libraries();
  const AVCodec* codec = nullptr;
  if (st->codecpar->codec_id == AV_CODEC_ID_AV1) codec = avcodec_find_decoder_by_name("libdav1d");
  if (!codec) codec = avcodec_find_decoder(st->codecpar->codec_id);
  if (!codec) fail(path, std::string("no decoder for codec ") + avcodec_get_name(st->codecpar->codec_id));
  d.dec.reset(avcodec_alloc_context3(codec));
  if (avcodec_parameters_to_context(d.dec.get(), st->codecpar) < 0) fail(path, "bad codec parameters");
  d.dec->pkt_timebase = st->time_base;
  d.dec->thread_count = threads;
  int rc = avcodec_open2(d.dec.get(), codec, nullptr);
  if (rc < 0) fail(path, "cannot open decoder: " + av_error(rc));
  const double slack = d.fps > 0 ? 0.5 / d.fps : 1e-3;
  if (start_s) d.window_start = *start_s - slack;
  if (end_s) d.window_end = *end_s - slack;
  if (start_s && *start_s > 0) {
    std::int64_t target =
        d.start_pts + static_cast<std::int64_t>(std::floor((*start_s - slack) / av_q2d(d.time_base)));
    rc = av_seek_frame(d.fmt.get(), d.stream, target, AVSEEK_FLAG_BACKWARD);
    if (rc < 0) {
      rc = av_seek_frame(d.fmt.get(), d.stream, d.start_pts, AVSEEK_FLAG_BACKWARD);
      if (rc < 0) fail(path, "cannot seek: " + av_error(rc));
    }
  }
}

VideoDecoder::~VideoDecoder() = default;
VideoDecoder::VideoDecoder(VideoDecoder&&) noexcept = default;
VideoDecoder& VideoDecoder::operator=(VideoDecoder&&) noexcept = default;

bool VideoDecoder::next(ImageRGB8& out) {
  Impl& d = *impl_;
  while (!d.done) {
    if (!d.decode_one()) {
      d.done = true;
      return false;
    }
    const double t = d.frame_time();
    if (t < d.window_start) {
      av_frame_unref(d.frame.get());
      continue;
    }
    if (t >= d.window_end) {
      av_frame_unref(d.frame.get());
      d.done = true;
      return false;
    }
    d.last_pts = t;
    d.to_rgb(out);
    av_frame_unref(d.frame.get());
    return true;
  }
  return false;
}

double VideoDecoder::pts_s() const { return impl_->last_pts; }
int VideoDecoder::width() const { return impl_->dec->width; }
int VideoDecoder::height() const { return impl_->dec->height; }
double VideoDecoder::fps() const { return impl_->fps; }
const std::filesystem::path& VideoDecoder::path() const { return impl_->path; }

// libsvtav1's handle setup switches its calling thread to SCHED_FIFO priority 99 where it may (as
// root), and every thread that thread starts afterwards inherits it: torch's pool, a policy
// server's, a test's. Its own encoder threads must keep it while they run (changing them
// mid-encode hung SVT-AV1 1.4, docs/io.md), so the calling thread's policy is put back only when
// the last encoder opened on it has been freed. One per encoder, destroyed after the codec
// context. An encoder freed on another thread leaves its opener as it is.
namespace {
class OpenerScheduling {
 public:
  OpenerScheduling() : opener_(pthread_self()) {
    if (depth_++ == 0) pthread_getschedparam(opener_, &policy_, &param_);
  }
  ~OpenerScheduling() {
    if (!pthread_equal(pthread_self(), opener_) || --depth_ > 0) return;
    pthread_setschedparam(opener_, policy_, &param_);
  }
  OpenerScheduling(const OpenerScheduling&) = delete;
  OpenerScheduling& operator=(const OpenerScheduling&) = delete;

 private:
  pthread_t opener_;
  // The opener's policy before its first open encoder; depth: its encoders alive.
  static thread_local int depth_;
  static thread_local int policy_;
  static thread_local sched_param param_;
};
thread_local int OpenerScheduling::depth_ = 0;
thread_local int OpenerScheduling::policy_ = SCHED_OTHER;
thread_local sched_param OpenerScheduling::param_{};
}  // namespace

// ---------------------------------------------------------------------------------------------
struct VideoEncoder::Impl {
  OpenerScheduling scheduling;  // first member: restored after `enc` is freed
  std::filesystem::path path;
  int width = 0, height = 0, fps = 0;
  std::string encoder_name;
  AVFormatContext* fmt = nullptr;
  std::unique_ptr<AVCodecContext, CodecCloser> enc;
  std::unique_ptr<AVFrame, FrameCloser> frame{av_frame_alloc()};
  std::unique_ptr<AVPacket, PacketCloser> packet{av_packet_alloc()};
  std::unique_ptr<SwsContext, SwsCloser> sws;
  AVStream* stream = nullptr;
  std::int64_t frames = 0;
  bool header_written = false;
  bool finished = false;

  void drain(bool flush) {
    if (flush) avcodec_send_frame(enc.get(), nullptr);
    while (true) {
      int rc = avcodec_receive_packet(enc.get(), packet.get());
      if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return;
      if (rc < 0) fail(path, "video encode error: " + av_error(rc));
      av_packet_rescale_ts(packet.get(), enc->time_base, stream->time_base);
      packet->stream_index = stream->index;
      rc = av_interleaved_write_frame(fmt, packet.get());
      if (rc < 0) fail(path, "cannot write video packet: " + av_error(rc));
    }
  }

  void close_file() {
    if (fmt) {
      if (fmt->pb) avio_closep(&fmt->pb);
      avformat_free_context(fmt);
      fmt = nullptr;
    }
  }
};

VideoEncoder::VideoEncoder(const std::filesystem::path& path, int width, int height, int fps,
                           VideoOptions options)
    : impl_(std::make_unique<Impl>()) {
  Impl& e = *impl_;
  e.path = path;
  e.width = width;
  e.height = height;
  e.fps = fps;
  if (width <= 0 || height <= 0) fail(path, "video size must be positive");
  if (fps <= 0) fail(path, "video fps must be positive, got " + std::to_string(fps));
  if (options.pix_fmt != "yuv420p") fail(path, "only pix_fmt yuv420p is supported, got " + options.pix_fmt);
  if (width % 2 || height % 2) {
    fail(path,
         "yuv420p needs even width and height, got " + std::to_string(width) + "x" + std::to_string(height));
  }
  quiet_libraries();
  const AVCodec* codec = nullptr;
  if (options.codec == VideoCodec::kAv1) {
    // Debian's SVT-AV1 (1.4) rejects frames smaller than 64x64; libaom encodes those.
    if (width >= 64 && height >= 64) codec = avcodec_find_encoder_by_name("libsvtav1");
    if (!codec) codec = avcodec_find_encoder_by_name("libaom-av1");
  } else {
    codec = avcodec_find_encoder_by_name("libx264");
  }
  if (!codec) fail(path, "no encoder available for the requested codec in this FFmpeg build");
  e.encoder_name = codec->name;

  int rc = avformat_alloc_output_context2(&e.fmt, nullptr, "mp4", path.c_str());
  if (rc < 0 || !e.fmt) fail(path, "cannot create MP4 muxer: " + av_error(rc));
  e.stream = avformat_new_stream(e.fmt, nullptr);
  e.enc.reset(avcodec_alloc_context3(codec));
  AVCodecContext* c = e.enc.get();
  c->width = width;
  c->height = height;
  c->pix_fmt = AV_PIX_FMT_YUV420P;
  c->time_base = AVRational{1, fps};
  c->framerate = AVRational{fps, 1};
  c->gop_size = options.gop;
  c->color_range = AVCOL_RANGE_MPEG;
  c->thread_count = options.threads;
  if (e.fmt->oformat->flags & AVFMT_GLOBALHEADER) c->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  AVDictionary* opts = nullptr;
  av_dict_set(&opts, "crf", std::to_string(options.crf).c_str(), 0);
  if (e.encoder_name == "libsvtav1") {
    av_dict_set(&opts, "preset", std::to_string(options.preset).c_str(), 0);
  } else if (e.encoder_name == "libaom-av1") {
    av_dict_set(&opts, "cpu-used", "8", 0);
    av_dict_set(&opts, "row-mt", "1", 0);
    av_dict_set(&opts, "usage", "realtime", 0);
  } else {
    static const char* kX264Presets[] = {"veryslow", "slower",   "slow",      "medium",   "fast",
                                         "faster",   "veryfast", "superfast", "ultrafast"};
    int i = std::clamp(options.preset * 8 / 13, 0, 8);
    av_dict_set(&opts, "preset", kX264Presets[i], 0);
  }
  rc = avcodec_open2(c, codec, &opts);
  av_dict_free(&opts);
  if (rc < 0) {
    e.close_file();
    fail(path, std::string("cannot open encoder ") + codec->name + ": " + av_error(rc));
  }
  avcodec_parameters_from_context(e.stream->codecpar, c);
  e.stream->time_base = c->time_base;
  e.stream->avg_frame_rate = c->framerate;
  rc = avio_open(&e.fmt->pb, path.c_str(), AVIO_FLAG_WRITE);
  if (rc < 0) {
    e.close_file();
    fail(path, "cannot create file: " + av_error(rc));
  }
  AVDictionary* mux = nullptr;
  av_dict_set(&mux, "movflags", "faststart", 0);
  rc = avformat_write_header(e.fmt, &mux);
  av_dict_free(&mux);
  if (rc < 0) {
    e.close_file();
    fail(path, "cannot write MP4 header: " + av_error(rc));
  }
  e.header_written = true;
  e.frame->format = AV_PIX_FMT_YUV420P;
  e.frame->width = width;
  e.frame->height = height;
  e.frame->color_range = AVCOL_RANGE_MPEG;
  if (av_frame_get_buffer(e.frame.get(), 0) < 0) fail(path, "out of memory for a video frame");
  e.sws.reset(sws_getContext(width, height, AV_PIX_FMT_RGB24, width, height, AV_PIX_FMT_YUV420P, SWS_BILINEAR,
                             nullptr, nullptr, nullptr));
  if (!e.sws) fail(path, "cannot create RGB->yuv420p converter");
}

VideoEncoder::~VideoEncoder() {
  Impl& e = *impl_;
  if (!e.finished) {
    // Debian's SVT-AV1 hangs in close unless it saw a frame and an end of stream: give it both
    // and discard the packets.
    if (e.enc && avcodec_is_open(e.enc.get())) {
      if (e.frames == 0 && e.frame->data[0]) {
        for (int p = 0; p < 3; ++p) {
          const int h = p ? (e.height + 1) / 2 : e.height;
          std::memset(e.frame->data[p], p ? 128 : 16, static_cast<std::size_t>(e.frame->linesize[p]) * h);
        }
        e.frame->pts = 0;
        avcodec_send_frame(e.enc.get(), e.frame.get());
      }
      avcodec_send_frame(e.enc.get(), nullptr);
      while (avcodec_receive_packet(e.enc.get(), e.packet.get()) == 0) av_packet_unref(e.packet.get());
    }
    e.close_file();
    std::error_code ec;
    std::filesystem::remove(e.path, ec);
  }
}

void VideoEncoder::add_frame(ConstImageView img) {
  Impl& e = *impl_;
  if (e.finished) fail(e.path, "add_frame after finish");
  if (img.width != e.width || img.height != e.height) {
    fail(e.path, "frame size " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                     " differs from the video's " + std::to_string(e.width) + "x" + std::to_string(e.height));
  }
  if (av_frame_make_writable(e.frame.get()) < 0) fail(e.path, "cannot make frame writable");
  const std::uint8_t* src[4] = {img.data, nullptr, nullptr, nullptr};
  int src_stride[4] = {static_cast<int>(img.stride), 0, 0, 0};
  sws_scale(e.sws.get(), src, src_stride, 0, e.height, e.frame->data, e.frame->linesize);
  e.frame->pts = e.frames++;
  int rc = avcodec_send_frame(e.enc.get(), e.frame.get());
  if (rc < 0) fail(e.path, "video encode error: " + av_error(rc));
  e.drain(false);
}

void VideoEncoder::finish() {
  Impl& e = *impl_;
  if (e.finished) return;
  e.drain(true);
  int rc = av_write_trailer(e.fmt);
  if (rc < 0) fail(e.path, "cannot write MP4 trailer: " + av_error(rc));
  e.close_file();
  e.finished = true;
}

std::int64_t VideoEncoder::frames_written() const { return impl_->frames; }
const std::string& VideoEncoder::encoder_name() const { return impl_->encoder_name; }

}  // namespace gp::io

// ---------------------------------------------------------------------------------------------
namespace gp::io {
namespace {

// The packets of the window [from_s, to_s) of `path`'s video stream, in file order.
struct SegmentPackets {
  std::unique_ptr<AVFormatContext, FormatCloser> fmt;
  int stream = -1;
  AVRational time_base{1, 1};
  std::vector<std::unique_ptr<AVPacket, PacketCloser>> packets;
  std::int64_t first_pts = 0;  // pts of the first packet of the window (stream units)
};

SegmentPackets read_segment(const std::filesystem::path& path, double from_s, double to_s) {
  SegmentPackets s;
  s.fmt = open_input(path);
  s.stream = find_video_stream(s.fmt.get(), path);
  AVStream* st = s.fmt->streams[s.stream];
  s.time_base = st->time_base;
  const std::int64_t start = st->start_time != AV_NOPTS_VALUE ? st->start_time : 0;
  const double fps = stream_fps(st);
  const double slack = fps > 0 ? 0.5 / fps : 1e-3;
  std::unique_ptr<AVPacket, PacketCloser> pkt(av_packet_alloc());
  bool first = true;
  while (true) {
    const int rc = av_read_frame(s.fmt.get(), pkt.get());
    if (rc == AVERROR_EOF) break;
    if (rc < 0) fail(path, "video read error (truncated or corrupt file?): " + av_error(rc));
    if (pkt->stream_index != s.stream || pkt->pts == AV_NOPTS_VALUE) {
      av_packet_unref(pkt.get());
      continue;
    }
    const double t = static_cast<double>(pkt->pts - start) * av_q2d(s.time_base);
    if (t >= from_s - slack && t < to_s - slack) {
      if (first) s.first_pts = pkt->pts;
      first = false;
      s.packets.emplace_back(av_packet_clone(pkt.get()));
    }
    av_packet_unref(pkt.get());
  }
  return s;
}

bool same_parameters(const AVCodecParameters* a, const AVCodecParameters* b) {
  return a->codec_id == b->codec_id && a->width == b->width && a->height == b->height &&
         a->format == b->format && a->extradata_size == b->extradata_size &&
         (a->extradata_size == 0 ||
          std::memcmp(a->extradata, b->extradata, static_cast<std::size_t>(a->extradata_size)) == 0);
}

}  // namespace

bool can_copy_segment(const std::filesystem::path& path, double from_s, double to_s, std::string* reason) {
  auto say = [&](const std::string& r) {
    if (reason) *reason = r;
    return false;
  };
  SegmentPackets s = read_segment(path, from_s, to_s);
  if (s.packets.empty()) return say("no frames in the window");
  if (!(s.packets.front()->flags & AV_PKT_FLAG_KEY)) return say("the window does not start on a keyframe");
  for (const auto& p : s.packets) {
    if (p->dts != AV_NOPTS_VALUE && p->dts != p->pts) return say("the stream reorders frames (B-frames)");
  }
  return true;
}

bool same_codec_parameters(const std::filesystem::path& a, const std::filesystem::path& b) {
  auto fa = open_input(a);
  auto fb = open_input(b);
  return same_parameters(fa->streams[find_video_stream(fa.get(), a)]->codecpar,
                         fb->streams[find_video_stream(fb.get(), b)]->codecpar);
}

struct VideoPacketWriter::Impl {
  std::filesystem::path path;
  int fps = 0;
  AVFormatContext* fmt = nullptr;
  AVStream* stream = nullptr;
  AVCodecParameters* params = nullptr;  // of the first appended file
  std::int64_t frames = 0;
  bool finished = false;

  void close_file() {
    if (fmt) {
      if (fmt->pb) avio_closep(&fmt->pb);
      avformat_free_context(fmt);
      fmt = nullptr;
    }
  }
};

VideoPacketWriter::VideoPacketWriter(const std::filesystem::path& path, int fps)
    : impl_(std::make_unique<Impl>()) {
  if (fps <= 0) fail(path, "video fps must be positive, got " + std::to_string(fps));
  impl_->path = path;
  impl_->fps = fps;
}

VideoPacketWriter::~VideoPacketWriter() {
  Impl& w = *impl_;
  avcodec_parameters_free(&w.params);
  if (!w.finished) {
    const bool opened = w.fmt != nullptr;
    w.close_file();
    std::error_code ec;
    if (opened) std::filesystem::remove(w.path, ec);
  }
}

bool VideoPacketWriter::compatible(const std::filesystem::path& src) const {
  if (!impl_->params) return true;
  auto fmt = open_input(src);
  const int idx = find_video_stream(fmt.get(), src);
  return same_parameters(impl_->params, fmt->streams[idx]->codecpar);
}

std::int64_t VideoPacketWriter::append(const std::filesystem::path& src, double from_s, double to_s) {
  Impl& w = *impl_;
  if (w.finished) fail(w.path, "append after finish");
  std::string why;
  if (!can_copy_segment(src, from_s, to_s, &why)) fail(src, "cannot copy frames without re-encoding: " + why);
  SegmentPackets s = read_segment(src, from_s, to_s);
  const AVCodecParameters* in_par = s.fmt->streams[s.stream]->codecpar;
  if (!w.params) {
    int rc = avformat_alloc_output_context2(&w.fmt, nullptr, "mp4", w.path.c_str());
    if (rc < 0 || !w.fmt) fail(w.path, "cannot create MP4 muxer: " + av_error(rc));
    w.stream = avformat_new_stream(w.fmt, nullptr);
    w.params = avcodec_parameters_alloc();
    avcodec_parameters_copy(w.params, in_par);
    avcodec_parameters_copy(w.stream->codecpar, in_par);
    w.stream->codecpar->codec_tag = 0;
    w.stream->time_base = AVRational{1, w.fps};
    w.stream->avg_frame_rate = AVRational{w.fps, 1};
    rc = avio_open(&w.fmt->pb, w.path.c_str(), AVIO_FLAG_WRITE);
    if (rc < 0) fail(w.path, "cannot create file: " + av_error(rc));
    AVDictionary* mux = nullptr;
    av_dict_set(&mux, "movflags", "faststart", 0);
    rc = avformat_write_header(w.fmt, &mux);
    av_dict_free(&mux);
    if (rc < 0) fail(w.path, "cannot write MP4 header: " + av_error(rc));
  } else if (!same_parameters(w.params, in_par)) {
    fail(src, "codec parameters differ from the first file copied into " + w.path.string());
  }
  const AVRational frame_tb{1, w.fps};
  for (auto& p : s.packets) {
    // Frame position within the window, rounded to whole frames: pts become exact k / fps.
    const double rel = static_cast<double>(p->pts - s.first_pts) * av_q2d(s.time_base) * w.fps;
    const std::int64_t k = w.frames + static_cast<std::int64_t>(std::llround(rel));
    p->pts = av_rescale_q(k, frame_tb, w.stream->time_base);
    p->dts = p->pts;
    p->duration = av_rescale_q(1, frame_tb, w.stream->time_base);
    p->stream_index = w.stream->index;
    p->pos = -1;
    const int rc = av_interleaved_write_frame(w.fmt, p.get());
    if (rc < 0) fail(w.path, "cannot write video packet: " + av_error(rc));
  }
  const auto n = static_cast<std::int64_t>(s.packets.size());
  w.frames += n;
  return n;
}

void VideoPacketWriter::finish() {
  Impl& w = *impl_;
  if (w.finished) return;
  if (!w.fmt) fail(w.path, "no frames were copied");
  const int rc = av_write_trailer(w.fmt);
  if (rc < 0) fail(w.path, "cannot write MP4 trailer: " + av_error(rc));
  w.close_file();
  w.finished = true;
}

std::int64_t VideoPacketWriter::frames_written() const { return impl_->frames; }

}  // namespace gp::io
