#pragma once
// The per-connection request/response transform of `gazeprompt serve`, free of networking so it
// can be tested on bytes.
//
// Request: one openpi observation frame (a msgpack map, see serve/msgpack_numpy.h). The head
// image at `head_key` must be a uint8 ('|u1') ndarray of shape [H, W, 3] (HWC, DROID/LIBERO) or
// [3, H, W] (CHW, ALOHA). The cue source sees the image as RGB HWC; the crosshair is drawn
// *in place* into the ndarray's bytes inside the frame (CHW: planes -> HWC scratch -> draw ->
// planes; lossless), so every other byte of the frame, other images included, is forwarded
// unchanged. Because the image keeps its size, the edited frame is exactly what re-encoding the
// edited observation with openpi's Packer would give for the client's own encoding choices.
//
// Response: the upstream's frame plus one top-level key "gazeprompt":
//   {"cue": str, "gaze": [x, y] | nil, "confidence": float | nil,
//    "timing_ms": {"decode", "cue", "draw", "upstream", "total": float}}
// gaze is in pixels of the head image as sent (core/image.h convention), i.e. the point the
// crosshair was centred on; nil when the cue drew nothing. confidence is the cue's (the gaze
// cue's, in [0, 1], runtime/streaming_predictor.h) whether or not a crosshair was drawn, so a
// prediction suppressed by --min-confidence still reports it; nil for cues without one.
//
// Episodes: the cue source is reset (a new episode) on the first request, whenever the str value
// of "prompt" changes, and after a gap longer than `episode_gap_s` between requests (robots
// re-home between episodes; openpi's protocol has no reset message). Times passed to the cue
// are seconds since the episode's first request. The cue source gets the latest "prompt" before
// every next() (CueSource::set_instruction; an empty instruction until a request carries one).
// All of this is core's CueStream (core/cue_stream.h), the path export draws through too.
//
// Thread-safety: one RequestProcessor per connection; not thread-safe.

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/crosshair.h"
#include "core/cue.h"
#include "core/cue_stream.h"

namespace gp::serve {

enum class ImageLayout { kAuto, kHwc, kChw };

// "auto" | "hwc" | "chw"; throws gp::UserError otherwise.
ImageLayout parse_layout(std::string_view name);

struct ProcessorOptions {
  std::string head_key;                     // e.g. "images/cam_high" or "observation/image"
  ImageLayout layout = ImageLayout::kAuto;  // auto: CHW iff shape[0] == 3 (openpi's own rule)
  double episode_gap_s = 5.0;               // <= 0 disables the gap rule
  CrosshairStyle style{};
};

struct StepInfo {
  std::string cue_name;
  Cue cue;
  bool drawn = false;
  bool chw = false;
  int width = 0;
  int height = 0;
  double decode_ms = 0.0;
  double cue_ms = 0.0;
  double draw_ms = 0.0;
  bool new_episode = false;
};

class RequestProcessor {
 public:
  RequestProcessor(ProcessorOptions options, std::unique_ptr<CueSource> cue);

  // Validates the request in [frame, frame + size), computes the cue and draws it in place.
  // `t_seconds` is the request's arrival time on a monotonic clock. Throws gp::UserError for a
  // malformed frame, a missing head key or a wrong dtype/shape; the frame is then untouched.
  StepInfo process_request(char* frame, std::size_t size, double t_seconds);

  // How many of the first `received` bytes of a request still arriving process_request will
  // leave as they are, so a caller may forward them before the rest arrives: all of them when
  // the cue source never draws (CueSource::may_draw), none otherwise (where the head image lies
  // is known only once the whole frame parses).
  std::size_t final_prefix(std::size_t received) const { return stream_.source().may_draw() ? 0 : received; }

  // The response for the client: `upstream` plus the "gazeprompt" key. Throws gp::UserError
  // when `upstream` is not a msgpack map.
  std::string process_response(std::string_view upstream, const StepInfo& step, double upstream_ms,
                               double total_ms) const;

  const ProcessorOptions& options() const { return options_; }

 private:
  ProcessorOptions options_;
  CueStream stream_;
  std::vector<std::uint8_t> scratch_;  // HWC copy of a CHW head image
};

}  // namespace gp::serve
