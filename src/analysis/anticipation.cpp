#include "analysis/anticipation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "core/error.h"

namespace gp::analysis {
namespace {

bool is_valid(std::span<const std::uint8_t> valid, std::int64_t t) {
  return valid.empty() || valid[static_cast<std::size_t>(t)] != 0;
}

bool within(Vec2 g, Vec2 c, double radius) {
  const double dx = g.x - c.x, dy = g.y - c.y;
  return dx * dx + dy * dy <= radius * radius;
}

void check_lengths(std::span<const Vec2> gaze, std::span<const std::uint8_t> valid) {
  if (!valid.empty() && valid.size() != gaze.size()) {
    throw UserError("gaze_valid has " + std::to_string(valid.size()) + " frames but gaze has " +
                    std::to_string(gaze.size()));
  }
}

}  // namespace

std::optional<std::int64_t> movement_onset(std::span<const double> state, std::int64_t dim,
                                           std::span<const int> joints, double fps,
                                           const OnsetOptions& options) {
  if (dim <= 0 || state.size() % static_cast<std::size_t>(dim) != 0) {
    throw UserError("movement_onset: state size " + std::to_string(state.size()) +
                    " is not a multiple of dim " + std::to_string(dim));
  }
  for (int j : joints) {
    if (j < 0 || j >= dim)
      throw UserError("movement_onset: joint index " + std::to_string(j) + " outside the state's " +
                      std::to_string(dim) + " dimensions");
  }
  const auto frames = static_cast<std::int64_t>(state.size()) / dim;
  int run = 0;
  for (std::int64_t t = 1; t < frames; ++t) {
    double vmax = 0.0;
    for (int j : joints) vmax = std::max(vmax, std::abs(state[t * dim + j] - state[(t - 1) * dim + j]) * fps);
    run = vmax > options.velocity_threshold ? run + 1 : 0;
    if (run >= options.consecutive) return t - options.consecutive + 1;
  }
  return std::nullopt;
}

std::optional<std::int64_t> dwell_start_containing(std::span<const Vec2> gaze,
                                                   std::span<const std::uint8_t> valid, std::int64_t t,
                                                   Vec2 centre, double radius) {
  check_lengths(gaze, valid);
  if (t < 0 || t >= static_cast<std::int64_t>(gaze.size())) return std::nullopt;
  if (is_valid(valid, t) && !within(gaze[t], centre, radius)) return std::nullopt;
  std::int64_t start = t;
  for (std::int64_t s = t; s >= 0; --s) {
    if (!is_valid(valid, s)) continue;
    if (!within(gaze[s], centre, radius)) break;
    start = s;
  }
  return start;
}

LeadResult movement_lead(std::span<const double> state, std::int64_t dim, std::span<const int> joints,
                         double fps, std::span<const Vec2> gaze, std::span<const std::uint8_t> valid,
                         double radius, const OnsetOptions& options) {
  check_lengths(gaze, valid);
  LeadResult r;
  r.event_frame = movement_onset(state, dim, joints, fps, options);
  if (!r.event_frame) {
    r.excluded_reason = "no movement onset";
    return r;
  }
  std::int64_t g = std::min<std::int64_t>(*r.event_frame, static_cast<std::int64_t>(gaze.size()) - 1);
  while (g >= 0 && !is_valid(valid, g)) --g;
  std::int64_t first_valid = 0;
  while (first_valid < static_cast<std::int64_t>(gaze.size()) && !is_valid(valid, first_valid)) ++first_valid;
  if (g < 0) {
    r.excluded_reason = "no valid gaze before onset";
    return r;
  }
  const auto s = dwell_start_containing(gaze, valid, g, gaze[g], radius);
  if (!s || *s <= first_valid) {
    r.excluded_reason = "dwell ongoing at start";
    return r;
  }
  r.lead_frames = *r.event_frame - *s;
  return r;
}

std::vector<GripperEvent> gripper_events(std::span<const double> gripper, const GripperOptions& options) {
  std::vector<GripperEvent> events;
  if (gripper.empty()) return events;
  const auto [lo_it, hi_it] = std::minmax_element(gripper.begin(), gripper.end());
  const double lo = *lo_it, hi = *hi_it;
  if (hi - lo < options.min_range) return events;
  auto openness = [&](double v) {
    const double u = (v - lo) / (hi - lo);
    return options.open_is_high ? u : 1.0 - u;
  };
  // Initial state: closed if below the midpoint of the hysteresis band.
  bool closed = openness(gripper[0]) < 0.5 * (options.closed_below + options.open_above);
  if (!(options.event_level >= options.closed_below && options.event_level <= options.open_above)) {
    throw UserError("gripper event level " + std::to_string(options.event_level) +
                    " must lie in [closed_below " + std::to_string(options.closed_below) + ", open_above " +
                    std::to_string(options.open_above) + "]");
  }
  std::size_t earliest = 1;  // an event is placed no earlier than the frame after the previous one
  for (std::size_t t = 1; t < gripper.size(); ++t) {
    const double u = openness(gripper[t]);
    const bool close_now = !closed && u < options.closed_below;
    const bool open_now = closed && u > options.open_above;
    if (!close_now && !open_now) continue;
    std::size_t s = t;
    while (s > earliest) {
      const double prev = openness(gripper[s - 1]);
      if (close_now ? !(prev < options.event_level) : !(prev > options.event_level)) break;
      --s;
    }
    closed = close_now;
    events.push_back({close_now ? GripperEvent::Kind::kGrasp : GripperEvent::Kind::kRelease,
                      static_cast<std::int64_t>(s)});
    earliest = t + 1;
  }
  return events;
}

std::optional<std::int64_t> final_dwell_onset(std::span<const Vec2> gaze, std::span<const std::uint8_t> valid,
                                              std::int64_t event_frame, Vec2 anchor, double radius,
                                              int min_frames) {
  check_lengths(gaze, valid);
  const auto frames = static_cast<std::int64_t>(gaze.size());
  std::optional<std::int64_t> best;
  std::int64_t run_start = -1;
  std::int64_t run_len = 0;
  auto close_run = [&] {
    if (run_start >= 0 && run_start <= event_frame && run_len >= min_frames) best = run_start;
    run_start = -1;
    run_len = 0;
  };
  for (std::int64_t t = 0; t < frames; ++t) {
    if (!is_valid(valid, t)) continue;
    if (within(gaze[t], anchor, radius)) {
      if (run_start < 0) {
        if (t > event_frame) break;  // later runs start after the event
        run_start = t;
      }
      ++run_len;
    } else {
      close_run();
    }
  }
  close_run();
  return best;
}

namespace {

void check_same_size(const ImageRGB8& a, const ImageRGB8& b) {
  if (a.width != b.width || a.height != b.height) {
    throw UserError("image difference: frames differ in size (" + std::to_string(a.width) + "x" +
                    std::to_string(a.height) + " vs " + std::to_string(b.width) + "x" +
                    std::to_string(b.height) + ")");
  }
}

int pixel_diff(const ImageRGB8& a, const ImageRGB8& b, int i) {
  int d = 0;
  for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(int(a.data[3 * i + c]) - int(b.data[3 * i + c])));
  return d;
}

// The 8-connected regions of mask == 1 with at least min_pixels pixels, largest first (the mask
// is consumed: visited pixels become 2, never 0); colour sums are taken from `before` / `after`
// (3 bytes per pixel) when given, with the surround (mask == 0 within `ring` pixels).
std::vector<ChangeBlob> blobs_of(std::vector<std::uint8_t>& changed, int w, int h, int min_pixels,
                                 const std::uint8_t* before, const std::uint8_t* after, int ring = 0,
                                 const std::uint8_t* event = nullptr, int event_threshold = 0) {
  std::vector<ChangeBlob> out;
  std::vector<int> stack, members;
  std::vector<int> ring_mark(static_cast<std::size_t>(w) * h, -1);
  for (int start = 0; start < w * h; ++start) {
    if (changed[start] != 1) continue;
    changed[start] = 2;
    stack.assign(1, start);
    members.clear();
    ChangeBlob b;
    double sx = 0.0, sy = 0.0;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      members.push_back(i);
      const int x = i % w, y = i / w;
      ++b.pixels;
      sx += x + 0.5;
      sy += y + 0.5;
      for (int c = 0; c < 3; ++c) {
        if (before) b.before_rgb[c] += before[3 * i + c];
        if (after) b.after_rgb[c] += after[3 * i + c];
      }
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
          const int j = ny * w + nx;
          if (changed[j] == 1) {
            changed[j] = 2;
            stack.push_back(j);
          }
        }
      }
    }
    if (b.pixels < min_pixels) continue;
    const double n = static_cast<double>(b.pixels);
    b.centroid = {sx / n, sy / n};
    for (int c = 0; c < 3; ++c) {
      b.before_rgb[c] /= n;
      b.after_rgb[c] /= n;
    }
    b.event_differs_before = b.event_differs_after = std::numeric_limits<double>::quiet_NaN();
    if (event && before && after) {
      std::int64_t db = 0, da = 0;
      for (int i : members) {
        int eb = 0, ea = 0;
        for (int c = 0; c < 3; ++c) {
          eb = std::max(eb, std::abs(int(event[3 * i + c]) - int(before[3 * i + c])));
          ea = std::max(ea, std::abs(int(event[3 * i + c]) - int(after[3 * i + c])));
        }
        db += eb > event_threshold;
        da += ea > event_threshold;
      }
      b.event_differs_before = static_cast<double>(db) / n;
      b.event_differs_after = static_cast<double>(da) / n;
    }
    if (ring > 0 && before && after) {
      for (int i : members) {
        const int x = i % w, y = i / w;
        for (int dy = -ring; dy <= ring; ++dy) {
          for (int dx = -ring; dx <= ring; ++dx) {
            const int nx = x + dx, ny = y + dy;
            if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
            const int j = ny * w + nx;
            if (changed[j] != 0 || ring_mark[j] == start) continue;
            ring_mark[j] = start;
            ++b.ring;
            for (int c = 0; c < 3; ++c) {
              b.before_ring_rgb[c] += before[3 * j + c];
              b.after_ring_rgb[c] += after[3 * j + c];
            }
          }
        }
      }
      for (int c = 0; c < 3 && b.ring > 0; ++c) {
        b.before_ring_rgb[c] /= static_cast<double>(b.ring);
        b.after_ring_rgb[c] /= static_cast<double>(b.ring);
      }
    }
    out.push_back(b);
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const ChangeBlob& a, const ChangeBlob& b) { return a.pixels > b.pixels; });
  return out;
}

std::optional<Vec2> largest_blob_centroid(std::vector<std::uint8_t>& changed, int w, int h, int min_pixels) {
  const auto blobs = blobs_of(changed, w, h, std::max(1, min_pixels), nullptr, nullptr);
  if (blobs.empty()) return std::nullopt;
  return blobs.front().centroid;
}

}  // namespace

std::optional<Vec2> largest_change_centroid(const ImageRGB8& before, const ImageRGB8& after,
                                            const DiffOptions& options) {
  check_same_size(before, after);
  const int w = before.width, h = before.height;
  std::vector<std::uint8_t> changed(static_cast<std::size_t>(w) * h, 0);
  for (int i = 0; i < w * h; ++i) changed[i] = pixel_diff(before, after, i) > options.threshold;
  return largest_blob_centroid(changed, w, h, options.min_pixels);
}

namespace {

// Per-pixel, per-channel median of the frames, and whether each pixel is settled (at least
// `fraction` of the frames within `tolerance` of the median in every channel).
void median_and_settled(std::span<const ImageRGB8> frames, int tolerance, double fraction,
                        std::vector<std::uint8_t>& median, std::vector<std::uint8_t>& settled) {
  const int n = static_cast<int>(frames.size());
  const int pixels = frames[0].width * frames[0].height;
  median.assign(static_cast<std::size_t>(pixels) * 3, 0);
  settled.assign(static_cast<std::size_t>(pixels), 0);
  std::vector<std::uint8_t> v(static_cast<std::size_t>(n));
  const int need = static_cast<int>(std::ceil(fraction * n));
  for (int i = 0; i < pixels; ++i) {
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < n; ++k) v[k] = frames[k].data[3 * i + c];
      std::nth_element(v.begin(), v.begin() + n / 2, v.end());
      median[3 * i + c] = v[n / 2];
    }
    int close = 0;
    for (int k = 0; k < n; ++k) {
      int d = 0;
      for (int c = 0; c < 3; ++c)
        d = std::max(d, std::abs(int(frames[k].data[3 * i + c]) - int(median[3 * i + c])));
      close += d <= tolerance;
    }
    settled[i] = close >= need;
  }
}

}  // namespace

std::vector<ChangeBlob> window_change_blobs(std::span<const ImageRGB8> before,
                                            std::span<const ImageRGB8> after, const ChangeOptions& o,
                                            const ImageRGB8* event) {
  if (before.empty() || after.empty()) return {};
  for (const ImageRGB8& f : before) check_same_size(before[0], f);
  for (const ImageRGB8& f : after) check_same_size(before[0], f);
  if (event) check_same_size(before[0], *event);
  const int w = before[0].width, h = before[0].height;
  std::vector<std::uint8_t> ma, sa, mb, sb;
  median_and_settled(before, o.static_threshold, o.stable_fraction, ma, sa);
  median_and_settled(after, o.static_threshold, o.stable_fraction, mb, sb);
  std::vector<std::uint8_t> changed(static_cast<std::size_t>(w) * h, 0);
  for (int i = 0; i < w * h; ++i) {
    int d = 0;
    for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(int(ma[3 * i + c]) - int(mb[3 * i + c])));
    changed[i] = sa[i] && sb[i] && d > o.changed_threshold;
  }
  return blobs_of(changed, w, h, std::max(1, o.min_pixels), ma.data(), mb.data(), std::max(0, o.ring_pixels),
                  event ? event->data.data() : nullptr, o.changed_threshold);
}

std::optional<Vec2> window_change_centroid(std::span<const ImageRGB8> before,
                                           std::span<const ImageRGB8> after, const ChangeOptions& o) {
  const auto blobs = window_change_blobs(before, after, o);
  if (blobs.empty()) return std::nullopt;
  return blobs.front().centroid;
}

double colour_distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  double d = 0.0;
  for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(a[c] - b[c]));
  return d;
}

bool ChangeBlob::departure() const {
  return ring > 0 &&
         colour_distance(after_rgb, after_ring_rgb) < colour_distance(before_rgb, before_ring_rgb);
}

const char* lead_kind_name(LeadKind kind) {
  switch (kind) {
    case LeadKind::kMovement:
      return "movement";
    case LeadKind::kGrasp:
      return "grasp";
    case LeadKind::kRelease:
      return "release";
  }
  return "?";
}

std::vector<LeadSummary> summarize_leads(const std::vector<LeadSample>& samples) {
  std::vector<LeadSummary> out;
  std::vector<std::vector<double>> values;
  for (const LeadSample& s : samples) {
    auto it = std::find_if(out.begin(), out.end(),
                           [&](const LeadSummary& x) { return x.task == s.task && x.kind == s.kind; });
    if (it == out.end()) {
      out.push_back({s.task, s.kind, 0, 0, 0.0, 0.0});
      values.emplace_back();
      it = out.end() - 1;
    }
    auto& v = values[static_cast<std::size_t>(it - out.begin())];
    if (s.lead_ms) {
      v.push_back(*s.lead_ms);
      ++it->n;
    } else {
      ++it->excluded;
    }
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    auto& v = values[i];
    if (v.empty()) {
      out[i].mean_ms = out[i].median_ms = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    double sum = 0.0;
    for (double x : v) sum += x;
    out[i].mean_ms = sum / static_cast<double>(v.size());
    std::sort(v.begin(), v.end());
    const std::size_t m = v.size() / 2;
    out[i].median_ms = v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
  }
  return out;
}

}  // namespace gp::analysis
