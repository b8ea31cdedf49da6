// The convex-polygon fill (row spans, interiors filled without the per-pixel distance) gives the
// same bytes as the per-pixel rule stated in raster.h, evaluated over the whole image.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sim/raster.h"
#include "sim/rng.h"

namespace gp::sim {
namespace {

void reference_polygon(const std::vector<Vec2>& pts, Rgb colour, double alpha, double grow, ImageView img) {
  const std::size_t n = pts.size();
  double area2 = 0.0;
  for (std::size_t i = 0; i < n; ++i) area2 += pts[i].x * pts[(i + 1) % n].y - pts[(i + 1) % n].x * pts[i].y;
  const double sign = area2 > 0 ? 1.0 : -1.0;
  auto byte = [](double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); };
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      double d = -1e30;
      for (std::size_t i = 0; i < n; ++i) {
        const Vec2& p = pts[i];
        const Vec2& q = pts[(i + 1) % n];
        const double ex = q.x - p.x, ey = q.y - p.y, len = std::hypot(ex, ey);
        if (len < 1e-12) continue;
        const double nx = sign * ey / len, ny = -sign * ex / len;
        d = std::max(d, nx * (x + 0.5) + ny * (y + 0.5) - (nx * p.x + ny * p.y));
      }
      const double cov = std::clamp(0.5 - d + grow, 0.0, 1.0) * alpha;
      std::uint8_t* px = img.pixel(x, y);
      if (cov <= 0.0) continue;
      if (cov >= 1.0) {
        px[0] = colour.r, px[1] = colour.g, px[2] = colour.b;
      } else {
        px[0] = byte(px[0] + (colour.r - px[0]) * cov);
        px[1] = byte(px[1] + (colour.g - px[1]) * cov);
        px[2] = byte(px[2] + (colour.b - px[2]) * cov);
      }
    }
}

TEST(SimRaster, ConvexPolygonEqualsThePerPixelRule) {
  Rng rng(5);
  long differing = 0, covered = 0;
  for (int k = 0; k < 2000; ++k) {
    ImageRGB8 a(64, 48), b(64, 48);
    const int n = 3 + rng.index(4);
    const double cx = rng.uniform(-20, 80), cy = rng.uniform(-20, 70), r = rng.uniform(0.3, 60);
    std::vector<Vec2> pts;
    for (int i = 0; i < n; ++i) {
      const double t = 6.283185307179586 * i / n + rng.uniform(0, 0.3);
      pts.push_back({cx + r * std::cos(t), cy + r * std::sin(t)});
    }
    const double grow = rng.chance(0.5) ? 0.5 : 0.0, alpha = rng.chance(0.3) ? 0.6 : 1.0;
    Canvas ca(a.view()), cb(b.view());
    ca.fill({10, 20, 30});
    cb.fill({10, 20, 30});
    ca.convex_polygon(pts, {200, 100, 50}, alpha, grow);
    reference_polygon(pts, {200, 100, 50}, alpha, grow, b.view());
    for (std::size_t i = 0; i < a.data.size(); ++i) {
      differing += a.data[i] != b.data[i];
      covered += b.data[i] != (i % 3 == 0 ? 10 : i % 3 == 1 ? 20 : 30);
    }
  }
  EXPECT_EQ(differing, 0);
  EXPECT_GT(covered, 100000) << "the polygons must cover something";
}

}  // namespace
}  // namespace gp::sim
