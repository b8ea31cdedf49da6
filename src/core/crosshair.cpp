#include "core/crosshair.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "core/error.h"

namespace gp {
namespace {

struct Geometry {
  double cx, cy;
  double half_arm, half_thick;  // px
  double r_out, r_in;           // px
  double extent;                // max distance of any covered point from the centre along x or y
};

void validate(const CrosshairStyle& s) {
  auto bad = [](double v) { return !std::isfinite(v) || v < 0.0; };
  if (bad(s.half_arm) || bad(s.arm_thickness) || bad(s.ring_radius) || bad(s.ring_thickness)) {
    throw UserError("crosshair style: sizes must be finite and >= 0 (half_arm " + std::to_string(s.half_arm) +
                    ", arm_thickness " + std::to_string(s.arm_thickness) + ", ring_radius " +
                    std::to_string(s.ring_radius) + ", ring_thickness " + std::to_string(s.ring_thickness) + ")");
  }
  if (!(s.opacity >= 0.0 && s.opacity <= 1.0)) {
    throw UserError("crosshair style: opacity must be in [0, 1], got " + std::to_string(s.opacity));
  }
}

Geometry geometry(int width, Vec2 c, const CrosshairStyle& s) {
  Geometry g;
  g.cx = c.x;
  g.cy = c.y;
  g.half_arm = s.half_arm * width;
  g.half_thick = 0.5 * s.arm_thickness * width;
  g.r_out = s.ring_radius * width;
  g.r_in = std::max(0.0, g.r_out - s.ring_thickness * width);
  g.extent = std::max({g.half_arm, g.half_thick, g.r_out});
  return g;
}

PixelRect bbox_of(int width, int height, const Geometry& g) {
  PixelRect r;
  r.x0 = std::max(0, static_cast<int>(std::floor(g.cx - g.extent)));
  r.y0 = std::max(0, static_cast<int>(std::floor(g.cy - g.extent)));
  r.x1 = std::min(width, static_cast<int>(std::ceil(g.cx + g.extent)));
  r.y1 = std::min(height, static_cast<int>(std::ceil(g.cy + g.extent)));
  return r;
}

struct Interval {
  double a, b;
};

// Insertion sort for the handful of elements used here (std::sort on tiny arrays trips GCC 12's
// -Warray-bounds).
template <class T, class Less>
void small_sort(T* v, int n, Less less) {
  for (int i = 1; i < n; ++i) {
    T key = v[i];
    int j = i - 1;
    for (; j >= 0 && less(key, v[j]); --j) v[j + 1] = v[j];
    v[j + 1] = key;
  }
}

// The union of the crosshair's cross-sections with the horizontal line at y, merged and sorted.
int cross_section(const Geometry& g, double y, std::array<Interval, 4>& out) {
  std::array<Interval, 4> raw;
  int n = 0;
  const double dy = std::abs(y - g.cy);
  if (dy < g.half_thick && g.half_arm > 0.0) raw[n++] = {g.cx - g.half_arm, g.cx + g.half_arm};
  if (dy < g.half_arm && g.half_thick > 0.0) raw[n++] = {g.cx - g.half_thick, g.cx + g.half_thick};
  if (dy < g.r_out) {
    const double xo = std::sqrt(g.r_out * g.r_out - dy * dy);
    if (dy < g.r_in) {
      const double xi = std::sqrt(g.r_in * g.r_in - dy * dy);
      raw[n++] = {g.cx - xo, g.cx - xi};
      raw[n++] = {g.cx + xi, g.cx + xo};
    } else {
      raw[n++] = {g.cx - xo, g.cx + xo};
    }
  }
  small_sort(raw.data(), n, [](const Interval& l, const Interval& r) { return l.a < r.a; });
  int m = 0;
  for (int i = 0; i < n; ++i) {
    if (raw[i].b <= raw[i].a) continue;
    if (m > 0 && raw[i].a <= out[m - 1].b) {
      out[m - 1].b = std::max(out[m - 1].b, raw[i].b);
    } else {
      out[m++] = raw[i];
    }
  }
  return m;
}

// Adds weight * |[a,b] ∩ [c, c+1]| to acc[c - x0] for every column c in [x0, x1).
void accumulate(const std::array<Interval, 4>& iv, int n, double weight, int x0, int x1, double* acc) {
  for (int i = 0; i < n; ++i) {
    const double a = std::max(iv[i].a, static_cast<double>(x0));
    const double b = std::min(iv[i].b, static_cast<double>(x1));
    if (b <= a) continue;
    const int c0 = static_cast<int>(std::floor(a));
    const int c1 = std::min(x1, static_cast<int>(std::ceil(b)));
    for (int c = c0; c < c1; ++c) {
      const double lo = std::max(a, static_cast<double>(c));
      const double hi = std::min(b, static_cast<double>(c + 1));
      acc[c - x0] += weight * (hi - lo);
    }
  }
}

constexpr int kRingSamplesPerPixel = 16;

}  // namespace

bool crosshair_center_valid(int width, int height, Vec2 c) {
  return std::isfinite(c.x) && std::isfinite(c.y) && c.x >= 0.0 && c.y >= 0.0 && c.x < width && c.y < height;
}

PixelRect crosshair_bbox(int width, int height, Vec2 center, const CrosshairStyle& style) {
  if (!crosshair_center_valid(width, height, center)) return {};
  validate(style);
  return bbox_of(width, height, geometry(width, center, style));
}

bool draw_crosshair(ImageView image, Vec2 center, const CrosshairStyle& style) {
  validate(style);
  if (image.data == nullptr || !crosshair_center_valid(image.width, image.height, center)) return false;
  const Geometry g = geometry(image.width, center, style);
  const PixelRect box = bbox_of(image.width, image.height, g);
  if (box.empty()) return true;

  // y positions where the cross-section changes discontinuously or has unbounded slope.
  const std::array<double, 8> breaks = {g.cy - g.half_thick, g.cy + g.half_thick, g.cy - g.half_arm,
                                        g.cy + g.half_arm,   g.cy - g.r_out,      g.cy + g.r_out,
                                        g.cy - g.r_in,       g.cy + g.r_in};
  const int w = box.x1 - box.x0;
  std::vector<double> acc(static_cast<std::size_t>(w));
  std::array<Interval, 4> iv;
  const double alpha = style.opacity;
  const double col[3] = {static_cast<double>(style.color[0]), static_cast<double>(style.color[1]),
                         static_cast<double>(style.color[2])};
  for (int row = box.y0; row < box.y1; ++row) {
    std::fill(acc.begin(), acc.end(), 0.0);
    std::array<double, 10> ys;
    int ny = 0;
    ys[ny++] = row;
    for (double b : breaks) {
      if (b > row && b < row + 1) ys[ny++] = b;
    }
    ys[ny++] = row + 1.0;
    small_sort(ys.data(), ny, [](double l, double r) { return l < r; });
    bool any = false;
    for (int s = 0; s + 1 < ny; ++s) {
      const double ya = ys[s], yb = ys[s + 1];
      const double len = yb - ya;
      if (len <= 0.0) continue;
      const double ym = 0.5 * (ya + yb);
      const bool in_ring_band = std::abs(ym - g.cy) < g.r_out;
      // Outside the ring's band every cross-section in the segment is the same rectangle union.
      const int k = in_ring_band ? std::max(1, static_cast<int>(std::ceil(len * kRingSamplesPerPixel))) : 1;
      for (int j = 0; j < k; ++j) {
        const double y = ya + (j + 0.5) * len / k;
        const int n = cross_section(g, y, iv);
        if (n == 0) continue;
        any = true;
        accumulate(iv, n, len / k, box.x0, box.x1, acc.data());
      }
    }
    if (!any) continue;
    for (int x = box.x0; x < box.x1; ++x) {
      const double cov = std::min(1.0, acc[x - box.x0]);
      if (cov <= 0.0) continue;
      const double k = alpha * cov;
      std::uint8_t* p = image.pixel(x, row);
      for (int ch = 0; ch < 3; ++ch) {
        const double v = p[ch] + (col[ch] - p[ch]) * k;
        p[ch] = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
      }
    }
  }
  return true;
}

}  // namespace gp
