#include "sim/raster.h"

#include <algorithm>
#include <cmath>

namespace gp::sim {

namespace {

// std::hypot is exact but slow; these distances need no overflow protection.
inline double norm(double x, double y) { return std::sqrt(x * x + y * y); }

std::uint8_t to_byte(double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }

// dst += (colour - dst) * coverage; full coverage writes the colour exactly.
inline void blend(std::uint8_t* p, Rgb colour, double cov) {
  if (cov <= 0.0) return;
  if (cov >= 1.0) {
    p[0] = colour.r;
    p[1] = colour.g;
    p[2] = colour.b;
  } else {
    p[0] = to_byte(p[0] + (colour.r - p[0]) * cov);
    p[1] = to_byte(p[1] + (colour.g - p[1]) * cov);
    p[2] = to_byte(p[2] + (colour.b - p[2]) * cov);
  }
}

}  // namespace

Rgb mix(Rgb a, Rgb b, double t) {
  return {to_byte(a.r + (b.r - a.r) * t), to_byte(a.g + (b.g - a.g) * t), to_byte(a.b + (b.b - a.b) * t)};
}

Rgb scale(Rgb a, double f) { return {to_byte(a.r * f), to_byte(a.g * f), to_byte(a.b * f)}; }

template <class DistanceFn>
void Canvas::shade(double x0, double y0, double x1, double y1, Rgb colour, double alpha, double grow,
                   const DistanceFn& distance) {
  const int c0 = std::max(0, static_cast<int>(std::floor(x0 - 1.0 - grow)));
  const int r0 = std::max(0, static_cast<int>(std::floor(y0 - 1.0 - grow)));
  const int c1 = std::min(img_.width - 1, static_cast<int>(std::ceil(x1 + 1.0 + grow)));
  const int r1 = std::min(img_.height - 1, static_cast<int>(std::ceil(y1 + 1.0 + grow)));
  for (int r = r0; r <= r1; ++r) {
    std::uint8_t* p = img_.pixel(c0, r);
    for (int c = c0; c <= c1; ++c, p += 3) {
      blend(p, colour, std::clamp(0.5 - distance(c + 0.5, r + 0.5) + grow, 0.0, 1.0) * alpha);
    }
  }
}

void Canvas::fill(Rgb colour) {
  for (int r = 0; r < img_.height; ++r) {
    std::uint8_t* p = img_.pixel(0, r);
    for (int c = 0; c < img_.width; ++c, p += 3) {
      p[0] = colour.r;
      p[1] = colour.g;
      p[2] = colour.b;
    }
  }
}

void Canvas::circle(Vec2 centre, double radius, Rgb colour, double alpha) {
  if (radius <= 0.0) return;
  shade(centre.x - radius, centre.y - radius, centre.x + radius, centre.y + radius, colour, alpha, 0.0,
        [&](double x, double y) { return norm(x - centre.x, y - centre.y) - radius; });
}

void Canvas::ring(Vec2 centre, double radius, double half_width, Rgb colour, double alpha) {
  const double outer = radius + half_width;
  shade(centre.x - outer, centre.y - outer, centre.x + outer, centre.y + outer, colour, alpha, 0.0,
        [&](double x, double y) { return std::abs(norm(x - centre.x, y - centre.y) - radius) - half_width; });
}

void Canvas::capsule(Vec2 a, Vec2 b, double radius, Rgb colour, double alpha) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double len2 = dx * dx + dy * dy;
  shade(std::min(a.x, b.x) - radius, std::min(a.y, b.y) - radius, std::max(a.x, b.x) + radius,
        std::max(a.y, b.y) + radius, colour, alpha, 0.0, [&](double x, double y) {
          double t = len2 > 0.0 ? ((x - a.x) * dx + (y - a.y) * dy) / len2 : 0.0;
          t = std::clamp(t, 0.0, 1.0);
          return norm(x - (a.x + t * dx), y - (a.y + t * dy)) - radius;
        });
}

void Canvas::convex_polygon(const std::vector<Vec2>& pts, Rgb colour, double alpha, double grow) {
  const std::size_t n = pts.size();
  if (n < 3) return;
  double area2 = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2& p = pts[i];
    const Vec2& q = pts[(i + 1) % n];
    area2 += p.x * q.y - q.x * p.y;
  }
  if (std::abs(area2) < 1e-9) return;
  const double sign = area2 > 0.0 ? 1.0 : -1.0;
  struct Edge {
    double nx, ny, c;  // outward unit normal, offset: distance = nx*x + ny*y - c
  };
  std::vector<Edge> edges;
  edges.reserve(n);
  double x0 = pts[0].x, x1 = pts[0].x, y0 = pts[0].y, y1 = pts[0].y;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2& p = pts[i];
    const Vec2& q = pts[(i + 1) % n];
    x0 = std::min(x0, p.x);
    x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y);
    y1 = std::max(y1, p.y);
    double ex = q.x - p.x, ey = q.y - p.y;
    const double len = std::hypot(ex, ey);
    if (len < 1e-12) continue;
    // For counter-clockwise winding in y-down coordinates (area2 > 0), outward is (ey, -ex).
    const double nx = sign * ey / len, ny = -sign * ex / len;
    edges.push_back({nx, ny, nx * p.x + ny * p.y});
  }
  auto distance = [&](double x, double y) {
    double d = -1e30;
    for (const Edge& e : edges) d = std::max(d, e.nx * x + e.ny * y - e.c);
    return d;
  };
  // Per row, only the pixels whose centres can be covered are shaded (the intersection of the
  // edges' half-planes widened to coverage > 0), and those certainly fully covered are filled
  // without evaluating the distance; pixels near the boundary take the exact path of shade(), so
  // the result equals shading the whole bounding box. Spans are padded by 1e-6 px for rounding.
  const int c_lo = std::max(0, static_cast<int>(std::floor(x0 - 1.0 - grow)));
  const int r0 = std::max(0, static_cast<int>(std::floor(y0 - 1.0 - grow)));
  const int c_hi = std::min(img_.width - 1, static_cast<int>(std::ceil(x1 + 1.0 + grow)));
  const int r1 = std::min(img_.height - 1, static_cast<int>(std::ceil(y1 + 1.0 + grow)));
  const bool opaque = alpha >= 1.0;
  auto span = [&](double y, double limit, double pad, double& lo, double& hi) {
    lo = -1e30;
    hi = 1e30;
    for (const Edge& e : edges) {
      const double rest = e.c + limit - e.ny * y;  // nx * x <= rest
      if (e.nx > 1e-12) {
        hi = std::min(hi, rest / e.nx + pad);
      } else if (e.nx < -1e-12) {
        lo = std::max(lo, rest / e.nx - pad);
      } else if (rest < -pad) {
        lo = 1e30;
      }
    }
  };
  for (int r = r0; r <= r1; ++r) {
    const double y = r + 0.5;
    double lo, hi, flo, fhi;
    span(y, 0.5 + grow, 1e-6, lo, hi);     // any coverage
    span(y, grow - 0.5, -1e-6, flo, fhi);  // full coverage
    // Clamped in double before the conversion: a span may be unbounded (+-1e30).
    auto to_col = [&](double v) { return static_cast<int>(std::clamp(v, c_lo - 1.0, c_hi + 1.0)); };
    const int a = std::max(c_lo, to_col(std::floor(lo - 0.5)));
    const int b = std::min(c_hi, to_col(std::ceil(hi - 0.5)));
    if (a > b) continue;
    const int fa = opaque ? to_col(std::ceil(flo - 0.5)) : b + 1;
    const int fb = opaque ? to_col(std::floor(fhi - 0.5)) : b;
    std::uint8_t* p = img_.pixel(a, r);
    for (int c = a; c <= b; ++c, p += 3) {
      if (c >= fa && c <= fb) {
        p[0] = colour.r;
        p[1] = colour.g;
        p[2] = colour.b;
        continue;
      }
      blend(p, colour, std::clamp(0.5 - distance(c + 0.5, y) + grow, 0.0, 1.0) * alpha);
    }
  }
}

}  // namespace gp::sim
