#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "core/blob.h"
#include "core/error.h"

namespace gp {
namespace {

ImageRGB8 background(int w, int h) {
  ImageRGB8 img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = img.view().pixel(x, y);
      p[0] = static_cast<std::uint8_t>(60 + (x * 3 + y) % 80);  // greyish-green table texture
      p[1] = static_cast<std::uint8_t>(90 + (x + 2 * y) % 60);
      p[2] = static_cast<std::uint8_t>(70 + (x + y) % 50);
    }
  return img;
}

// Fills the pixels whose centres lie within radius r of c; returns the exact centroid and count.
std::pair<Vec2, int> disc(ImageRGB8& img, Vec2 c, double r, const std::uint8_t* rgb) {
  double sx = 0, sy = 0;
  int n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const double dx = x + 0.5 - c.x, dy = y + 0.5 - c.y;
      if (dx * dx + dy * dy <= r * r) {
        std::uint8_t* p = img.view().pixel(x, y);
        // Shade towards the bottom right like a lit sphere (V from 1.0 down to about 0.6).
        const double shade = 1.0 - 0.4 * std::max(0.0, (dx + dy) / (2 * r));
        for (int k = 0; k < 3; ++k) p[k] = static_cast<std::uint8_t>(std::lround(rgb[k] * shade));
        sx += x + 0.5;
        sy += y + 0.5;
        ++n;
      }
    }
  return {{sx / n, sy / n}, n};
}

// Floating-point HSV reference; bounds are closed (with a 1e-9 tolerance for float rounding).
bool reference_in_range(int r, int g, int b, const BlobConfig& c) {
  const double mx = std::max({r, g, b}) / 255.0, mn = std::min({r, g, b}) / 255.0, d = mx - mn;
  const double v = mx, s = mx > 0 ? d / mx : 0.0;
  double h = 0;
  if (d > 0) {
    if (mx == r / 255.0)
      h = 60 * std::fmod((g - b) / 255.0 / d + 6.0, 6.0);
    else if (mx == g / 255.0)
      h = 60 * ((b - r) / 255.0 / d + 2);
    else
      h = 60 * ((r - g) / 255.0 / d + 4);
  }
  const double e = 1e-9;
  const bool lo = h >= c.h_min_deg - e, hi = h <= c.h_max_deg + e;
  const bool h_ok = c.h_min_deg <= c.h_max_deg ? (lo && hi) : (lo || hi);
  return h_ok && s >= c.s_min - e && s <= c.s_max + e && v >= c.v_min - e && v <= c.v_max + e;
}

TEST(HsvTest, MatchesFloatingPointReference) {
  std::mt19937 rng(7);
  const BlobConfig wrap{350, 15, 0.3, 0.9, 0.2, 0.95, 4, 8};
  int agree = 0, total = 0, inside = 0;
  for (const BlobConfig& c : {BlobConfig{}, wrap}) {
    for (int i = 0; i < 200000; ++i) {
      const int r = rng() % 256, g = rng() % 256, b = rng() % 256;
      const bool ref = reference_in_range(r, g, b, c);
      agree += in_hsv_range(r, g, b, c) == ref;
      inside += ref;
      ++total;
    }
  }
  EXPECT_EQ(agree, total);
  EXPECT_GT(inside, 1000);
}

TEST(HsvTest, SimdPathEqualsScalarPath) {
  // Colours concentrated near the default and a wrapping range's bounds, in widths that exercise
  // the 32-pixel blocks and the scalar tail.
  std::mt19937 rng(11);
  const BlobConfig wrap{340, 20, 0.3, 0.9, 0.2, 0.95, 4, 8};
  const BlobConfig narrow{21.0, 21.5, 0.9, 0.95, 0.5, 1.0, 1, 4};
  for (const BlobConfig& c : {BlobConfig{}, wrap, narrow}) {
    for (int w : {224, 37, 31, 64, 5}) {
      ImageRGB8 img(w, 48);
      for (std::size_t i = 0; i < img.data.size(); i += 3) {
        const int base = rng() % 4;
        if (base == 0) {  // near the ball colour
          img.data[i] = static_cast<std::uint8_t>(200 + rng() % 56);
          img.data[i + 1] = static_cast<std::uint8_t>(40 + rng() % 120);
          img.data[i + 2] = static_cast<std::uint8_t>(rng() % 90);
        } else {
          for (int k = 0; k < 3; ++k) img.data[i + k] = static_cast<std::uint8_t>(rng() % 256);
        }
      }
      const std::vector<std::uint8_t> fast = hsv_mask(img.view(), c, true);
      const std::vector<std::uint8_t> slow = hsv_mask(img.view(), c, false);
      ASSERT_EQ(fast, slow) << "width " << w << " hue [" << c.h_min_deg << ", " << c.h_max_deg << "]";
      for (std::size_t p = 0; p < slow.size(); ++p) {
        const std::uint8_t* px = &img.data[3 * p];
        ASSERT_EQ(slow[p], in_hsv_range(px[0], px[1], px[2], c) ? 1 : 0);
      }
    }
  }
}

TEST(HsvTest, DefaultRangeSelectsOrangeOnly) {
  const BlobConfig c;
  EXPECT_TRUE(in_hsv_range(kDefaultBallRgb[0], kDefaultBallRgb[1], kDefaultBallRgb[2], c));
  EXPECT_TRUE(in_hsv_range(255, 128, 0, c));     // 30 deg
  EXPECT_TRUE(in_hsv_range(153, 69, 12, c));     // the ball colour at V 0.6
  EXPECT_FALSE(in_hsv_range(255, 255, 255, c));  // white
  EXPECT_FALSE(in_hsv_range(128, 128, 128, c));  // grey
  EXPECT_FALSE(in_hsv_range(0, 0, 0, c));        // black
  EXPECT_FALSE(in_hsv_range(255, 0, 0, c));      // red
  EXPECT_FALSE(in_hsv_range(255, 255, 0, c));    // yellow
  EXPECT_FALSE(in_hsv_range(0, 255, 255, c));    // the cyan crosshair
  EXPECT_FALSE(in_hsv_range(224, 172, 150, c));  // skin-like, low saturation
  EXPECT_FALSE(in_hsv_range(60, 27, 5, c));      // too dark (V 0.24)
}

TEST(BlobDetector, FindsBallCentroid) {
  ImageRGB8 img = background(224, 224);
  const auto [centroid, area] = disc(img, {131.3, 77.8}, 7.5, kDefaultBallRgb);
  const std::optional<Blob> blob = detect_blob(img.view());
  ASSERT_TRUE(blob);
  EXPECT_EQ(blob->area, area);
  EXPECT_NEAR(blob->centroid.x, centroid.x, 1e-9);
  EXPECT_NEAR(blob->centroid.y, centroid.y, 1e-9);
  EXPECT_NEAR(blob->centroid.x, 131.3, 0.3);
  EXPECT_NEAR(blob->centroid.y, 77.8, 0.3);
  EXPECT_EQ(blob->x0, 124);
  EXPECT_EQ(blob->x1, 139);
}

TEST(BlobDetector, PicksLargestOfSeveral) {
  ImageRGB8 img = background(224, 224);
  disc(img, {30, 30}, 4, kDefaultBallRgb);
  const auto [c_big, n_big] = disc(img, {150, 180}, 9, kDefaultBallRgb);
  disc(img, {200, 20}, 6, kDefaultBallRgb);
  const std::optional<Blob> blob = detect_blob(img.view());
  ASSERT_TRUE(blob);
  EXPECT_EQ(blob->area, n_big);
  EXPECT_NEAR(blob->centroid.x, c_big.x, 1e-9);
  EXPECT_NEAR(blob->centroid.y, c_big.y, 1e-9);
}

TEST(BlobDetector, UShapeMergesAcrossRows) {
  // A U: two columns joined only at the bottom row; union-find must merge them.
  ImageRGB8 img(20, 20);
  auto set = [&](int x, int y) {
    std::uint8_t* p = img.view().pixel(x, y);
    p[0] = kDefaultBallRgb[0];
    p[1] = kDefaultBallRgb[1];
    p[2] = kDefaultBallRgb[2];
  };
  for (int y = 2; y < 12; ++y) {
    set(3, y);
    set(12, y);
  }
  for (int x = 3; x <= 12; ++x) set(x, 12);
  // A separate 15-pixel bar: smaller than the 30-pixel U.
  for (int x = 2; x < 17; ++x) set(x, 17);
  const std::optional<Blob> blob = detect_blob(img.view());
  ASSERT_TRUE(blob);
  EXPECT_EQ(blob->area, 30);
  EXPECT_EQ(blob->y0, 2);
  EXPECT_EQ(blob->y1, 13);
}

TEST(BlobDetector, ConnectivityEightVsFour) {
  // A diagonal line of 6 pixels: one blob with 8-connectivity, six with 4-connectivity.
  ImageRGB8 img(10, 10);
  for (int i = 0; i < 6; ++i) {
    std::uint8_t* p = img.view().pixel(i + 2, i + 1);
    p[0] = 255;
    p[1] = 115;
    p[2] = 20;
  }
  BlobConfig c8;
  c8.min_area = 1;
  const auto b8 = detect_blob(img.view(), c8);
  ASSERT_TRUE(b8);
  EXPECT_EQ(b8->area, 6);
  BlobConfig c4 = c8;
  c4.connectivity = 4;
  const auto b4 = detect_blob(img.view(), c4);
  ASSERT_TRUE(b4);
  EXPECT_EQ(b4->area, 1);
  EXPECT_DOUBLE_EQ(b4->centroid.x, 2.5);  // the first in raster order
  EXPECT_DOUBLE_EQ(b4->centroid.y, 1.5);
  c8.min_area = 7;
  EXPECT_FALSE(detect_blob(img.view(), c8));
}

TEST(BlobDetector, NoBallNoDetection) {
  ImageRGB8 img = background(224, 224);
  EXPECT_FALSE(detect_blob(img.view()));
}

TEST(BlobDetector, BallAtImageBordersAndStride) {
  const int w = 64, h = 48, stride = 3 * w + 5;
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(stride) * h, 0);
  // Padding bytes hold the ball colour: they must not be read as pixels.
  for (int y = 0; y < h; ++y)
    for (int k = 3 * w; k + 2 < stride; k += 3) {
      buf[y * stride + k] = 255;
      buf[y * stride + k + 1] = 115;
      buf[y * stride + k + 2] = 20;
    }
  ImageView v{buf.data(), w, h, stride};
  for (int y = 40; y < 48; ++y)
    for (int x = 58; x < 64; ++x) {
      std::uint8_t* p = v.pixel(x, y);
      p[0] = 255;
      p[1] = 115;
      p[2] = 20;
    }
  const auto blob = BlobDetector().detect(v);
  ASSERT_TRUE(blob);
  EXPECT_EQ(blob->area, 48);
  EXPECT_DOUBLE_EQ(blob->centroid.x, 61.0);
  EXPECT_DOUBLE_EQ(blob->centroid.y, 44.0);
}

TEST(BlobDetector, DetectorIsReusable) {
  BlobDetector det;
  ImageRGB8 a = background(100, 100);
  disc(a, {20, 20}, 5, kDefaultBallRgb);
  ImageRGB8 b = background(100, 100);
  const auto [cb, nb] = disc(b, {70, 60}, 5, kDefaultBallRgb);
  ASSERT_TRUE(det.detect(a.view()));
  const auto blob = det.detect(b.view());
  ASSERT_TRUE(blob);
  EXPECT_NEAR(blob->centroid.x, cb.x, 1e-9);
  EXPECT_EQ(blob->area, nb);
  const ImageRGB8 empty = background(100, 100);
  EXPECT_FALSE(det.detect(empty.view()));
}

TEST(BlobDetector, RejectsBadConfig) {
  BlobConfig c;
  c.connectivity = 6;
  EXPECT_THROW(BlobDetector{c}, UserError);
  c = {};
  c.s_min = 1.2;
  EXPECT_THROW(BlobDetector{c}, UserError);
  c = {};
  c.h_max_deg = 400;
  EXPECT_THROW(BlobDetector{c}, UserError);
  c = {};
  c.min_area = 0;
  EXPECT_THROW(BlobDetector{c}, UserError);
}

}  // namespace
}  // namespace gp
