#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "core/crosshair.h"
#include "core/error.h"

namespace gp {
namespace {

ImageRGB8 filled(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  ImageRGB8 img(w, h);
  for (std::size_t i = 0; i < img.data.size(); i += 3) {
    img.data[i] = r;
    img.data[i + 1] = g;
    img.data[i + 2] = b;
  }
  return img;
}

// Area (box) downsampling of a float image [h, w, 3] to [h * s, w * s, 3] with s = out_w / w,
// handling the fractional source pixels that straddle output pixel borders.
std::vector<double> area_downsample(const ImageRGB8& src, int out_w, int out_h) {
  const double sx = static_cast<double>(src.width) / out_w;
  const double sy = static_cast<double>(src.height) / out_h;
  std::vector<double> out(static_cast<std::size_t>(out_w) * out_h * 3, 0.0);
  for (int oy = 0; oy < out_h; ++oy) {
    const double y0 = oy * sy, y1 = (oy + 1) * sy;
    for (int ox = 0; ox < out_w; ++ox) {
      const double x0 = ox * sx, x1 = (ox + 1) * sx;
      double acc[3] = {0, 0, 0};
      for (int y = static_cast<int>(std::floor(y0)); y < static_cast<int>(std::ceil(y1)); ++y) {
        const double wy = std::min(y1, y + 1.0) - std::max(y0, static_cast<double>(y));
        for (int x = static_cast<int>(std::floor(x0)); x < static_cast<int>(std::ceil(x1)); ++x) {
          const double wx = std::min(x1, x + 1.0) - std::max(x0, static_cast<double>(x));
          const std::uint8_t* p = &src.data[(static_cast<std::size_t>(y) * src.width + x) * 3];
          for (int c = 0; c < 3; ++c) acc[c] += wx * wy * p[c];
        }
      }
      for (int c = 0; c < 3; ++c)
        out[(static_cast<std::size_t>(oy) * out_w + ox) * 3 + c] = acc[c] / (sx * sy);
    }
  }
  return out;
}

TEST(Crosshair, DefaultsMatchPaper) {
  CrosshairStyle s;
  EXPECT_DOUBLE_EQ(s.half_arm * 2160.0, 120.0);
  EXPECT_NEAR(s.half_arm * 224.0, 12.44, 0.01);
  EXPECT_EQ(s.color[0], 0);
  EXPECT_EQ(s.color[1], 255);
  EXPECT_EQ(s.color[2], 255);
  EXPECT_GT(s.opacity, 0.0);
  EXPECT_LE(s.opacity, 1.0);
}

// docs/core.md's shape at 2160 px: arms 20 px thick, a ring of outer radius 40 and thickness
// 14, opacity 0.85 (measured on the drawn pixels, not read off the struct).
TEST(Crosshair, ShapeAtTheDocumentedSizesAndOpacity) {
  const CrosshairStyle s;
  EXPECT_DOUBLE_EQ(s.opacity, 0.85);
  const int w = 2160;
  ImageRGB8 img(w, w);
  const double c = 1080.0;
  ASSERT_TRUE(draw_crosshair(img.view(), {c, c}, s));
  auto coverage = [&](int x, int y) { return img.view().pixel(x, y)[1] / (255.0 * s.opacity); };
  // Arm thickness: the summed coverage across the horizontal arm, 80 px right of the centre.
  double across = 0;
  for (int y = 1000; y < 1160; ++y) across += coverage(1160, y);
  EXPECT_NEAR(across, 20.0, 0.05);
  // Arm length: covered out to 120 px from the centre, nothing beyond.
  EXPECT_GT(coverage(static_cast<int>(c) + 118, static_cast<int>(c)), 0.99);
  EXPECT_EQ(coverage(static_cast<int>(c) + 122, static_cast<int>(c)), 0.0);
  // Ring: along the diagonal, past the arms (10 px either side of each axis), covered from
  // radius 26 to 40 only.
  double ring = 0;
  for (int k = 12; k < 60; ++k) {
    const int x = static_cast<int>(c) + k;
    ring += coverage(x, x) * std::sqrt(2.0);
    const double r = std::hypot(x + 0.5 - c, x + 0.5 - c);
    if (r < 24.0 || r > 42.0) {
      EXPECT_EQ(coverage(x, x), 0.0) << r;
    }
    if (r > 28.0 && r < 38.0) {
      EXPECT_GT(coverage(x, x), 0.99) << r;
    }
  }
  EXPECT_NEAR(ring, 14.0, 1.5);
  // A fully covered pixel is 0.85 cyan over the background.
  EXPECT_EQ(img.view().pixel(1160, 1080)[1], static_cast<int>(std::lround(255 * 0.85)));
  EXPECT_EQ(img.view().pixel(1160, 1080)[0], 0);
}

TEST(Crosshair, DrawsCyanAtCentreWithOpacity) {
  ImageRGB8 img = filled(224, 224, 100, 50, 200);
  ASSERT_TRUE(draw_crosshair(img.view(), {112.0, 112.0}));
  // Pixel (111, 112) is fully inside the horizontal arm (|dy| <= 0.5 < 1.04, dx in arm).
  const std::uint8_t* p = img.view().pixel(104, 111);
  const double a = CrosshairStyle{}.opacity;
  EXPECT_EQ(p[0], static_cast<int>(std::lround(100 * (1 - a))));
  EXPECT_EQ(p[1], static_cast<int>(std::lround(50 + (255 - 50) * a)));
  EXPECT_EQ(p[2], static_cast<int>(std::lround(200 + (255 - 200) * a)));
  // Far from the arms (in the quadrant between them, outside the ring) nothing changes.
  const std::uint8_t* q = img.view().pixel(104, 104);
  EXPECT_EQ(q[0], 100);
  EXPECT_EQ(q[1], 50);
  EXPECT_EQ(q[2], 200);
}

TEST(Crosshair, TotalCoverageEqualsShapeArea) {
  // On a black image with opacity 1 and colour (0,255,0) the green channel sums coverage*255.
  CrosshairStyle s;
  s.opacity = 1.0;
  s.color = {0, 255, 0};
  const int w = 2160;
  ImageRGB8 img(w, 400);
  ASSERT_TRUE(draw_crosshair(img.view(), {1000.3, 200.7}, s));
  double sum = 0;
  for (std::size_t i = 1; i < img.data.size(); i += 3) sum += img.data[i] / 255.0;
  const double a = s.half_arm * w, t = s.arm_thickness * w, ro = s.ring_radius * w,
               ri = ro - s.ring_thickness * w;
  // Union area: two arms minus their central square, plus the ring parts outside the arms.
  const double cross = 2 * (2 * a) * t - t * t;
  // Ring area outside the two arm bands, computed numerically on a fine grid.
  double ring_out = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double x = -ro + 2 * ro * (i + 0.5) / n, y = -ro + 2 * ro * (j + 0.5) / n;
      const double r2 = x * x + y * y;
      if (r2 <= ro * ro && r2 >= ri * ri && std::abs(x) >= t / 2 && std::abs(y) >= t / 2) ring_out += 1;
    }
  }
  ring_out *= (2 * ro / n) * (2 * ro / n);
  // 8-bit rounding moves each partly covered pixel by at most 1/510; the ring's y-sampling adds less.
  std::printf("covered area %.3f px^2, analytic %.3f px^2\n", sum, cross + ring_out);
  EXPECT_NEAR(sum, cross + ring_out, 0.001 * (cross + ring_out));
}

TEST(Crosshair, DirectAt224MatchesDownsampledFrom2160) {
  const Vec2 c224{101.37, 87.81};
  const double s = 2160.0 / 224.0;
  ImageRGB8 small = filled(224, 224, 90, 120, 40);
  ImageRGB8 big = filled(2160, 2160, 90, 120, 40);
  ASSERT_TRUE(draw_crosshair(small.view(), c224));
  ASSERT_TRUE(draw_crosshair(big.view(), {c224.x * s, c224.y * s}));
  const std::vector<double> down = area_downsample(big, 224, 224);
  double abs_sum = 0, max_abs = 0, drawn_sum = 0;
  int changed = 0, drawn = 0;
  const std::uint8_t bg[3] = {90, 120, 40};
  for (std::size_t i = 0; i < down.size(); ++i) {
    const double e = std::abs(down[i] - small.data[i]);
    abs_sum += e;
    max_abs = std::max(max_abs, e);
    if (small.data[i] != bg[i % 3] || std::abs(down[i] - bg[i % 3]) > 0.5) {
      drawn_sum += e;
      ++drawn;
    }
  }
  // Mean over the crosshair's bounding box (the pixels that can differ at all).
  const PixelRect box = crosshair_bbox(224, 224, c224);
  for (int y = box.y0; y < box.y1; ++y)
    for (int x = box.x0; x < box.x1; ++x) changed += 3;
  const double mae_box = abs_sum / changed;
  const double mae_drawn = drawn_sum / drawn;
  RecordProperty("mae_box", std::to_string(mae_box));
  RecordProperty("mae_drawn", std::to_string(mae_drawn));
  RecordProperty("max_abs", std::to_string(max_abs));
  std::printf(
      "crosshair 224 vs 2160->224: MAE %.4f levels over the bbox, %.4f over the %d drawn channel values, "
      "max %.3f\n",
      mae_box, mae_drawn, drawn, max_abs);
  // Measured (docs/core.md): MAE 0.052 over the bbox, 0.20 over drawn values, max 0.96; what is
  // left is the 8-bit rounding at each scale (up to 0.5 each).
  EXPECT_LT(mae_box, 0.1);
  EXPECT_LT(mae_drawn, 0.4);
  EXPECT_LT(max_abs, 1.2);
}

TEST(Crosshair, ClipsAtBordersAndCorner) {
  for (Vec2 c : {Vec2{0.0, 0.0}, Vec2{223.99, 223.99}, Vec2{0.2, 112.0}, Vec2{112.0, 223.5}}) {
    ImageRGB8 img = filled(224, 224, 0, 0, 0);
    ASSERT_TRUE(draw_crosshair(img.view(), c)) << c.x << "," << c.y;
    const PixelRect box = crosshair_bbox(224, 224, c);
    EXPECT_GE(box.x0, 0);
    EXPECT_GE(box.y0, 0);
    EXPECT_LE(box.x1, 224);
    EXPECT_LE(box.y1, 224);
    const int cx = std::min(223, static_cast<int>(c.x)), cy = std::min(223, static_cast<int>(c.y));
    EXPECT_GT(img.view().pixel(cx, cy)[1], 100) << "centre pixel not drawn at " << c.x << "," << c.y;
  }
}

TEST(Crosshair, TouchesOnlyBoundingBox) {
  ImageRGB8 img = filled(300, 200, 10, 20, 30);
  const Vec2 c{150.4, 99.6};
  ASSERT_TRUE(draw_crosshair(img.view(), c));
  const PixelRect box = crosshair_bbox(300, 200, c);
  EXPECT_LE(box.x1 - box.x0, 2 * static_cast<int>(std::ceil(CrosshairStyle{}.half_arm * 300)) + 2);
  int inside_changed = 0;
  for (int y = 0; y < 200; ++y) {
    for (int x = 0; x < 300; ++x) {
      const std::uint8_t* p = img.view().pixel(x, y);
      const bool changed = p[0] != 10 || p[1] != 20 || p[2] != 30;
      const bool inside = x >= box.x0 && x < box.x1 && y >= box.y0 && y < box.y1;
      if (!inside) {
        ASSERT_FALSE(changed) << "pixel outside bbox changed at " << x << "," << y;
      }
      inside_changed += changed;
    }
  }
  EXPECT_GT(inside_changed, 50);
}

TEST(Crosshair, RespectsStrideAndLeavesPaddingAlone) {
  const int w = 50, h = 40, stride = 3 * w + 7;
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(stride) * h, 77);
  ImageView v{buf.data(), w, h, stride};
  ASSERT_TRUE(draw_crosshair(v, {49.0, 20.0}));
  for (int y = 0; y < h; ++y)
    for (int k = 3 * w; k < stride; ++k) ASSERT_EQ(buf[static_cast<std::size_t>(y) * stride + k], 77);
}

TEST(Crosshair, InvalidCentreDrawsNothing) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (Vec2 c : {Vec2{nan, 10}, Vec2{10, nan}, Vec2{inf, 10}, Vec2{-0.01, 10}, Vec2{224.0, 10},
                 Vec2{10, 224.0}, Vec2{-inf, -inf}}) {
    ImageRGB8 img = filled(224, 224, 1, 2, 3);
    const std::vector<std::uint8_t> before = img.data;
    EXPECT_FALSE(draw_crosshair(img.view(), c)) << c.x << "," << c.y;
    EXPECT_EQ(img.data, before);
    EXPECT_TRUE(crosshair_bbox(224, 224, c).empty());
  }
}

TEST(Crosshair, ZeroOpacityChangesNothingAndBadStyleThrows) {
  ImageRGB8 img = filled(64, 64, 5, 6, 7);
  const auto before = img.data;
  CrosshairStyle s;
  s.opacity = 0.0;
  EXPECT_TRUE(draw_crosshair(img.view(), {32, 32}, s));
  EXPECT_EQ(img.data, before);
  s.opacity = 1.5;
  EXPECT_THROW(draw_crosshair(img.view(), {32, 32}, s), UserError);
  s = {};
  s.half_arm = -1;
  EXPECT_THROW(draw_crosshair(img.view(), {32, 32}, s), UserError);
}

TEST(Crosshair, SymmetricAboutPixelCentre) {
  ImageRGB8 img = filled(101, 101, 0, 0, 0);
  ASSERT_TRUE(draw_crosshair(img.view(), {50.5, 50.5}));
  for (int y = 0; y < 101; ++y)
    for (int x = 0; x < 101; ++x) {
      ASSERT_EQ(img.view().pixel(x, y)[1], img.view().pixel(100 - x, y)[1]);
      ASSERT_EQ(img.view().pixel(x, y)[1], img.view().pixel(y, x)[1]);
    }
}

}  // namespace
}  // namespace gp
