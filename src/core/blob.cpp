#include "core/blob.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "core/error.h"

namespace gp {
namespace {

// Integer thresholds of one BlobConfig, so the per-pixel test is comparisons of products.
struct Thresholds {
  int v_lo, v_hi;        // on max(R,G,B) in 0..255
  int s_lo_q, s_hi_q;    // S in units of 1/65536
  int h_lo_q, h_hi_q;    // hue in units of 1/16 degree
  bool wrap;
};

Thresholds thresholds(const BlobConfig& c) {
  Thresholds t;
  t.v_lo = static_cast<int>(std::ceil(c.v_min * 255.0 - 1e-9));
  t.v_hi = static_cast<int>(std::floor(c.v_max * 255.0 + 1e-9));
  t.s_lo_q = static_cast<int>(std::ceil(c.s_min * 65536.0 - 1e-6));
  t.s_hi_q = static_cast<int>(std::floor(c.s_max * 65536.0 + 1e-6));
  t.h_lo_q = static_cast<int>(std::lround(c.h_min_deg * 16.0));
  t.h_hi_q = static_cast<int>(std::lround(c.h_max_deg * 16.0));
  t.wrap = c.h_min_deg > c.h_max_deg;
  return t;
}

inline bool test_pixel(int r, int g, int b, const Thresholds& t) {
  const int mx = std::max(r, std::max(g, b));
  const int mn = std::min(r, std::min(g, b));
  const int d = mx - mn;
  // hue * d in degrees: the hexcone sector of the maximal channel.
  int hd = (r == mx) ? 60 * (g - b) : (g == mx) ? 60 * (b - r) + 120 * d : 60 * (r - g) + 240 * d;
  hd += (hd < 0) ? 360 * d : 0;
  const int h16 = 16 * hd;
  const bool v_ok = (mx >= t.v_lo) & (mx <= t.v_hi);
  const bool s_ok = (d * 65536 >= t.s_lo_q * mx) & (d * 65536 <= t.s_hi_q * mx) & ((mx > 0) | (t.s_lo_q <= 0));
  const bool lo = h16 >= t.h_lo_q * d;
  const bool hi = h16 <= t.h_hi_q * d;
  const bool h_ok = t.wrap ? (lo | hi) : (lo & hi);
  return v_ok & s_ok & h_ok;
}

void validate(const BlobConfig& c) {
  auto unit = [](double v) { return std::isfinite(v) && v >= 0.0 && v <= 1.0; };
  auto deg = [](double v) { return std::isfinite(v) && v >= 0.0 && v <= 360.0; };
  if (!unit(c.s_min) || !unit(c.s_max) || !unit(c.v_min) || !unit(c.v_max) || c.s_min > c.s_max ||
      c.v_min > c.v_max) {
    throw UserError("blob config: S and V bounds must satisfy 0 <= min <= max <= 1, got S [" +
                    std::to_string(c.s_min) + ", " + std::to_string(c.s_max) + "], V [" + std::to_string(c.v_min) +
                    ", " + std::to_string(c.v_max) + "]");
  }
  if (!deg(c.h_min_deg) || !deg(c.h_max_deg)) {
    throw UserError("blob config: hue bounds must be in [0, 360] degrees, got [" + std::to_string(c.h_min_deg) +
                    ", " + std::to_string(c.h_max_deg) + "]");
  }
  if (c.connectivity != 4 && c.connectivity != 8) {
    throw UserError("blob config: connectivity must be 4 or 8, got " + std::to_string(c.connectivity));
  }
  if (c.min_area < 1) throw UserError("blob config: min_area must be >= 1, got " + std::to_string(c.min_area));
}

}  // namespace

bool in_hsv_range(std::uint8_t r, std::uint8_t g, std::uint8_t b, const BlobConfig& config) {
  return test_pixel(r, g, b, thresholds(config));
}

BlobDetector::BlobDetector(BlobConfig config) : config_(config) { validate(config_); }

std::optional<Blob> BlobDetector::detect(ConstImageView image) {
  if (image.data == nullptr || image.width <= 0 || image.height <= 0) return std::nullopt;
  const Thresholds t = thresholds(config_);
  const int w = image.width;
  // 8-connectivity joins runs that touch diagonally: widen the overlap test by one pixel.
  const int slack = config_.connectivity == 8 ? 1 : 0;
  mask_.assign(static_cast<std::size_t>(w) + 8, 0);
  runs_.clear();

  auto find = [this](int i) {
    while (runs_[i].parent != i) {
      runs_[i].parent = runs_[runs_[i].parent].parent;
      i = runs_[i].parent;
    }
    return i;
  };

  std::size_t prev_begin = 0, prev_end = 0;
  for (int y = 0; y < image.height; ++y) {
    const std::uint8_t* px = image.pixel(0, y);
    std::uint8_t* m = mask_.data();
    for (int x = 0; x < w; ++x) m[x] = test_pixel(px[3 * x], px[3 * x + 1], px[3 * x + 2], t);

    const std::size_t cur_begin = runs_.size();
    int x = 0;
    while (x < w) {
      // Skip 8 background pixels at a time (mask_ is padded with zeros past w).
      std::uint64_t word;
      std::memcpy(&word, m + x, 8);
      if (word == 0) {
        x += 8;
        continue;
      }
      if (!m[x]) {
        ++x;
        continue;
      }
      const int start = x;
      while (x < w && m[x]) ++x;
      runs_.push_back({y, start, x, static_cast<int>(runs_.size())});
    }
    // Join each new run with the previous row's runs it touches (both lists are sorted).
    std::size_t p = prev_begin;
    for (std::size_t c = cur_begin; c < runs_.size(); ++c) {
      const int cs = runs_[c].start - slack, ce = runs_[c].end + slack;
      while (p < prev_end && runs_[p].end <= cs) ++p;
      for (std::size_t q = p; q < prev_end && runs_[q].start < ce; ++q) {
        const int a = find(static_cast<int>(q)), b = find(static_cast<int>(c));
        if (a != b) runs_[std::max(a, b)].parent = std::min(a, b);
      }
    }
    prev_begin = cur_begin;
    prev_end = runs_.size();
  }
  if (runs_.empty()) return std::nullopt;

  stats_.assign(runs_.size(), Stats{0, 0.0, 0.0, 0, 0, 0, 0});
  for (std::size_t i = 0; i < runs_.size(); ++i) {
    const Run& r = runs_[i];
    Stats& s = stats_[find(static_cast<int>(i))];
    const int len = r.end - r.start;
    if (s.area == 0) {
      s.x0 = r.start;
      s.x1 = r.end;
      s.y0 = r.row;
      s.y1 = r.row + 1;
    } else {
      s.x0 = std::min(s.x0, r.start);
      s.x1 = std::max(s.x1, r.end);
      s.y0 = std::min(s.y0, r.row);
      s.y1 = std::max(s.y1, r.row + 1);
    }
    s.area += len;
    s.sum_x += 0.5 * len * (static_cast<double>(r.start) + r.end);
    s.sum_y += len * (r.row + 0.5);
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < stats_.size(); ++i) {
    if (stats_[i].area > stats_[best].area) best = i;
  }
  const Stats& s = stats_[best];
  if (s.area < config_.min_area) return std::nullopt;
  Blob blob;
  blob.area = static_cast<int>(s.area);
  blob.centroid = {s.sum_x / s.area, s.sum_y / s.area};
  blob.x0 = s.x0;
  blob.y0 = s.y0;
  blob.x1 = s.x1;
  blob.y1 = s.y1;
  return blob;
}

std::optional<Blob> detect_blob(ConstImageView image, const BlobConfig& config) {
  BlobDetector detector(config);
  return detector.detect(image);
}

}  // namespace gp
