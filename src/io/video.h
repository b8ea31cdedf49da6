#pragma once
// Video files through FFmpeg's libraries (libavformat/libavcodec/libswscale).
//
// VideoDecoder: sequential decode of stream 0 of a file (MP4 with AV1 via libdav1d, or
// H.264, or anything else libavcodec decodes) into packed RGB24 (BT.601, limited range input,
// converted by swscale). Timestamps are presentation times in seconds from the start of the
// file (stream start time subtracted). An optional window [start_s, end_s) restricts output to
// frames whose pts lies in it (with a half-frame slack, see below); the decoder seeks to the
// keyframe before start_s and decodes forward, so every returned frame is decoded once.
//
// VideoEncoder: RGB24 frames in, one video stream in an MP4 out, frame i at pts i / fps.
// AV1 through libsvtav1 with LeRobot's defaults (yuv420p, g=2, crf=30, preset=12); if this
// FFmpeg lacks libsvtav1, or the frame is under 64x64 (Debian's SVT-AV1 1.4 rejects those), it
// uses libaom-av1 (encoder_name() says which). H.264 through libx264. The file is complete only after
// finish(); the destructor without finish() closes and deletes it.
//
// VideoPacketWriter: compressed packets of frame windows of other MP4 files into one new MP4,
// without decoding (LeRobot v3.0 <-> v2.1 conversion). can_copy_segment() says whether a
// window can be copied: it must start on a keyframe and hold no reordered frames.
//
// Errors: unreadable/corrupt/truncated files and unsupported streams throw gp::UserError naming
// the file. Thread-safety: each object is single-threaded; distinct objects are independent.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "core/image.h"

namespace gp::io {

enum class VideoCodec { kAv1, kH264 };

// "av1" or "h264" (a command-line --codec value); throws gp::UserError naming the value otherwise.
VideoCodec parse_video_codec(const std::string& name);

struct VideoOptions {
  VideoCodec codec = VideoCodec::kAv1;  // AV1 through SVT-AV1, like LeRobot
  int crf = 30;
  int gop = 2;
  int preset = 12;  // SVT-AV1 preset (H.264: mapped to an x264 preset)
  std::string pix_fmt = "yuv420p";
  int threads = 0;  // encoder threads; 0 lets the encoder choose
};

// Stream facts as LeRobot's info.json "info" block records them.
struct VideoProbe {
  int width = 0;
  int height = 0;
  std::string codec;        // libav canonical name: "av1", "h264", ...
  std::string pix_fmt;      // "yuv420p", ...
  double fps = 0.0;         // average frame rate
  double duration_s = 0.0;  // stream duration (container duration when the stream has none)
  std::int64_t frames = 0;  // frame count from the container (0 when unknown)
  bool has_audio = false;
};
VideoProbe probe_video(const std::filesystem::path& path);

class VideoDecoder {
 public:
  // Opens `path`. Frames with pts < start_s - slack or pts >= end_s - slack are skipped /
  // end the stream, where slack = half a frame period (so a window [a, b) given in exact
  // frame times selects frames a*fps .. b*fps-1 even when pts are rounded by the container).
  explicit VideoDecoder(const std::filesystem::path& path, std::optional<double> start_s = std::nullopt,
                        std::optional<double> end_s = std::nullopt, int threads = 0);
  ~VideoDecoder();
  VideoDecoder(VideoDecoder&&) noexcept;
  VideoDecoder& operator=(VideoDecoder&&) noexcept;

  // Decodes the next frame in the window into `out` (buffer reused when the size matches).
  // False at the end of the window or the file.
  bool next(ImageRGB8& out);
  double pts_s() const;  // pts of the frame last returned by next(), seconds
  int width() const;
  int height() const;
  double fps() const;  // average frame rate of the stream
  const std::filesystem::path& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class VideoEncoder {
 public:
  // Creates `path` (parent must exist). width/height must be even for yuv420p.
  // libsvtav1 may make the calling thread SCHED_FIFO 99 (as root); that thread's scheduling is
  // put back when the last encoder it opened is destroyed on it (docs/io.md).
  VideoEncoder(const std::filesystem::path& path, int width, int height, int fps, VideoOptions options = {});
  ~VideoEncoder();
  VideoEncoder(const VideoEncoder&) = delete;
  VideoEncoder& operator=(const VideoEncoder&) = delete;

  // Appends one frame (must be width x height); its pts is frames_written() / fps.
  void add_frame(ConstImageView frame);
  // Flushes the encoder and writes the MP4 trailer. Idempotent.
  void finish();
  std::int64_t frames_written() const;
  const std::string& encoder_name() const;  // "libsvtav1", "libaom-av1" or "libx264"

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Whether the frames with pts in [from_s, to_s) of `path` (same half-frame slack as
// VideoDecoder; to_s may be +inf) can be copied as compressed packets: the window is non-empty,
// its first packet is a keyframe, and every packet's dts equals its pts (no reordering, so
// windows can be concatenated). When not, `reason` (if given) says why.
bool can_copy_segment(const std::filesystem::path& path, double from_s, double to_s,
                      std::string* reason = nullptr);

// True when the video streams of both files have equal codec parameters (codec, size, pixel
// format, extradata), so their packets can go into one stream.
bool same_codec_parameters(const std::filesystem::path& a, const std::filesystem::path& b);

class VideoPacketWriter {
 public:
  // Creates `path` (parent must exist); frame k of the output has pts k / fps.
  VideoPacketWriter(const std::filesystem::path& path, int fps);
  ~VideoPacketWriter();  // without finish(), deletes the file
  VideoPacketWriter(const VideoPacketWriter&) = delete;
  VideoPacketWriter& operator=(const VideoPacketWriter&) = delete;

  // True when `src`'s video stream has the codec parameters (codec, size, pixel format,
  // extradata) of the first appended file; always true before the first append.
  bool compatible(const std::filesystem::path& src) const;
  // Appends the packets of the window (see can_copy_segment, which must hold) after the frames
  // already written. Returns the number of frames appended.
  std::int64_t append(const std::filesystem::path& src, double from_s, double to_s);
  void finish();  // writes the MP4 trailer; idempotent. Needs at least one frame.
  std::int64_t frames_written() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gp::io
