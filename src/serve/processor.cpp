#include "serve/processor.h"

#include <chrono>
#include <cstring>

#include "core/error.h"
#include "serve/msgpack_numpy.h"

namespace gp::serve {
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

std::string shape_text(const std::vector<std::int64_t>& shape) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  return s + (shape.size() == 1 ? ",)" : ")");
}

}  // namespace

ImageLayout parse_layout(std::string_view name) {
  if (name == "auto") return ImageLayout::kAuto;
  if (name == "hwc") return ImageLayout::kHwc;
  if (name == "chw") return ImageLayout::kChw;
  throw UserError("image layout '" + std::string(name) + "': expected auto, hwc or chw");
}

RequestProcessor::RequestProcessor(ProcessorOptions options, std::unique_ptr<CueSource> cue)
    : options_(std::move(options)),
      stream_(std::move(cue), CueStreamOptions{options_.style, options_.episode_gap_s}) {
  if (options_.head_key.empty()) throw UserError("--head-key: must name the head image key");
}

StepInfo RequestProcessor::process_request(char* frame, std::size_t size, double t_seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  StepInfo step;
  step.cue_name = stream_.source().name();
  const Frame decoded = unpack_frame(frame, size, "request");
  const msgpack::object& root = decoded.root();
  if (root.type != msgpack::type::MAP) throw UserError("request: expected a msgpack map of observations");
  const msgpack::object* head = find_path(root, options_.head_key);
  if (head == nullptr) throw UserError("request: head image key '" + options_.head_key + "' not found");
  const NdArrayView image = as_ndarray(*head, options_.head_key);
  if (image.dtype != "|u1") {
    throw UserError("'" + options_.head_key + "': dtype '" + std::string(image.dtype) +
                    "' is not supported, expected uint8 ('|u1')");
  }
  const auto& shape = image.shape;
  const bool rank3 = shape.size() == 3;
  bool chw = false;
  switch (options_.layout) {
    case ImageLayout::kAuto:
      chw = rank3 && shape[0] == 3;
      break;
    case ImageLayout::kChw:
      chw = true;
      break;
    case ImageLayout::kHwc:
      chw = false;
      break;
  }
  const bool ok =
      rank3 && (chw ? shape[0] == 3 : shape[2] == 3) && shape[0] > 0 && shape[1] > 0 && shape[2] > 0;
  if (!ok) {
    throw UserError("'" + options_.head_key + "': shape " + shape_text(shape) + " is not " +
                    (options_.layout == ImageLayout::kAuto ? "(H, W, 3) or (3, H, W)"
                     : chw                                 ? "(3, H, W)"
                                                           : "(H, W, 3)"));
  }
  step.chw = chw;
  step.height = static_cast<int>(chw ? shape[1] : shape[0]);
  step.width = static_cast<int>(chw ? shape[2] : shape[1]);

  std::optional<std::string_view> prompt;
  if (const msgpack::object* p = find_path(root, "prompt")) prompt = as_str(*p);
  step.new_episode = stream_.observe(t_seconds, prompt);

  // The ndarray's bytes live inside `frame`; the view is const only because the decoder is.
  auto* pixels =
      reinterpret_cast<std::uint8_t*>(frame) + (image.data - reinterpret_cast<const std::uint8_t*>(frame));
  const std::size_t plane = static_cast<std::size_t>(step.width) * step.height;
  ImageView view{pixels, step.width, step.height, 3 * static_cast<std::ptrdiff_t>(step.width)};
  if (chw) {
    scratch_.resize(3 * plane);
    for (std::size_t i = 0; i < plane; ++i) {
      scratch_[3 * i + 0] = pixels[i];
      scratch_[3 * i + 1] = pixels[plane + i];
      scratch_[3 * i + 2] = pixels[2 * plane + i];
    }
    view.data = scratch_.data();
  }
  step.decode_ms = ms_since(t0);

  const auto t1 = std::chrono::steady_clock::now();
  step.cue = stream_.cue(ConstImageView(view), t_seconds);
  step.cue_ms = ms_since(t1);

  const auto t2 = std::chrono::steady_clock::now();
  step.drawn = stream_.draw(view, step.cue);
  if (step.drawn) {
    if (chw) {
      // Only the crosshair's box changed; write back just those pixels.
      const PixelRect box = crosshair_bbox(step.width, step.height, *step.cue.point, options_.style);
      for (int y = box.y0; y < box.y1; ++y) {
        for (int x = box.x0; x < box.x1; ++x) {
          const std::size_t i = static_cast<std::size_t>(y) * step.width + x;
          pixels[i] = scratch_[3 * i + 0];
          pixels[plane + i] = scratch_[3 * i + 1];
          pixels[2 * plane + i] = scratch_[3 * i + 2];
        }
      }
    }
  }
  step.draw_ms = ms_since(t2);
  return step;
}

std::string RequestProcessor::process_response(std::string_view upstream, const StepInfo& step,
                                               double upstream_ms, double total_ms) const {
  msgpack::sbuffer value(256);
  msgpack::packer<msgpack::sbuffer> pk(value);
  pk.pack_map(4);
  pk.pack(std::string_view("cue"));
  pk.pack(std::string_view(step.cue_name));
  pk.pack(std::string_view("gaze"));
  if (step.drawn) {
    pk.pack_array(2);
    pk.pack_double(step.cue.point->x);
    pk.pack_double(step.cue.point->y);
  } else {
    pk.pack_nil();
  }
  pk.pack(std::string_view("confidence"));
  if (step.cue.confidence) {
    pk.pack_double(*step.cue.confidence);
  } else {
    pk.pack_nil();
  }
  pk.pack(std::string_view("timing_ms"));
  pk.pack_map(5);
  pk.pack(std::string_view("decode"));
  pk.pack_double(step.decode_ms);
  pk.pack(std::string_view("cue"));
  pk.pack_double(step.cue_ms);
  pk.pack(std::string_view("draw"));
  pk.pack_double(step.draw_ms);
  pk.pack(std::string_view("upstream"));
  pk.pack_double(upstream_ms);
  pk.pack(std::string_view("total"));
  pk.pack_double(total_ms);
  return with_top_level_key(upstream, "gazeprompt", std::string_view(value.data(), value.size()),
                            "upstream response");
}

}  // namespace gp::serve
