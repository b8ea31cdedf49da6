#include "prompt/image_ops.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"

namespace gp::prompt {

namespace {

struct Tap {
  int index;
  double weight;
};

// For each output index, the source indices under [start + i*scale, start + (i+1)*scale) and
// their overlap lengths, normalised to sum 1.
std::vector<std::vector<Tap>> box_taps(double start, double length, int out, int limit) {
  std::vector<std::vector<Tap>> taps(out);
  const double scale = length / out;
  for (int i = 0; i < out; ++i) {
    const double a = start + i * scale;
    const double b = a + scale;
    double total = 0.0;
    for (int s = std::max(0, static_cast<int>(std::floor(a)));
         s < std::min(limit, static_cast<int>(std::ceil(b))); ++s) {
      const double w = std::min(b, s + 1.0) - std::max(a, static_cast<double>(s));
      if (w > 0.0) {
        taps[i].push_back({s, w});
        total += w;
      }
    }
    if (taps[i].empty()) {
      taps[i].push_back({std::clamp(static_cast<int>(std::floor(a)), 0, limit - 1), 1.0});
      total = 1.0;
    }
    for (Tap& t : taps[i]) t.weight /= total;
  }
  return taps;
}

}  // namespace

void resample_area(ConstImageView src, double x, double y, double w, double h, int out_w, int out_h,
                   ImageRGB8& out) {
  GP_CHECK(out_w > 0 && out_h > 0, "resample_area: empty output");
  if (out.width != out_w || out.height != out_h) out = ImageRGB8(out_w, out_h);
  const bool integral = x == std::floor(x) && y == std::floor(y) && w == out_w && h == out_h;
  if (integral && x >= 0 && y >= 0 && x + w <= src.width && y + h <= src.height) {
    for (int r = 0; r < out_h; ++r) {
      std::copy_n(src.pixel(static_cast<int>(x), static_cast<int>(y) + r), 3 * out_w,
                  out.data.data() + 3 * out_w * r);
    }
    return;
  }
  const auto cols = box_taps(x, w, out_w, src.width);
  const auto rows = box_taps(y, h, out_h, src.height);
  std::vector<double> line(3 * static_cast<std::size_t>(out_w));
  for (int r = 0; r < out_h; ++r) {
    std::fill(line.begin(), line.end(), 0.0);
    for (const Tap& ty : rows[r]) {
      for (int c = 0; c < out_w; ++c) {
        for (const Tap& tx : cols[c]) {
          const std::uint8_t* p = src.pixel(tx.index, ty.index);
          const double wgt = ty.weight * tx.weight;
          line[3 * c] += wgt * p[0];
          line[3 * c + 1] += wgt * p[1];
          line[3 * c + 2] += wgt * p[2];
        }
      }
    }
    std::uint8_t* o = out.data.data() + 3 * static_cast<std::size_t>(out_w) * r;
    for (int k = 0; k < 3 * out_w; ++k)
      o[k] = static_cast<std::uint8_t>(std::clamp(std::lround(line[k]), 0L, 255L));
  }
}

void sample_bilinear(ConstImageView src, Vec2 p, std::uint8_t rgb[3]) {
  const double fx = std::clamp(p.x - 0.5, 0.0, src.width - 1.0);
  const double fy = std::clamp(p.y - 0.5, 0.0, src.height - 1.0);
  const int x0 = static_cast<int>(fx);
  const int y0 = static_cast<int>(fy);
  const int x1 = std::min(x0 + 1, src.width - 1);
  const int y1 = std::min(y0 + 1, src.height - 1);
  const double ax = fx - x0;
  const double ay = fy - y0;
  for (int ch = 0; ch < 3; ++ch) {
    const double top = (1 - ax) * src.pixel(x0, y0)[ch] + ax * src.pixel(x1, y0)[ch];
    const double bottom = (1 - ax) * src.pixel(x0, y1)[ch] + ax * src.pixel(x1, y1)[ch];
    rgb[ch] = static_cast<std::uint8_t>(std::clamp(std::lround((1 - ay) * top + ay * bottom), 0L, 255L));
  }
}

void render_raw_from_view(const Calibration& c, ConstImageView view, ImageRGB8& raw) {
  GP_CHECK(view.width == c.view_width && view.height == c.view_height, "render_raw_from_view: view size");
  if (raw.width != c.raw_width || raw.height != c.raw_height) raw = ImageRGB8(c.raw_width, c.raw_height);
  std::fill(raw.data.begin(), raw.data.end(), 0);
  const int half = c.raw_width / 2;
  const int x0 = static_cast<int>(std::floor(c.crop_x));
  const int y0 = static_cast<int>(std::floor(c.crop_y));
  const int x1 = static_cast<int>(std::ceil(c.crop_x + c.crop_width));
  const int y1 = static_cast<int>(std::ceil(c.crop_y + c.crop_height));
  ImageView out = raw.view();
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      const Vec2 q = raw_to_view(c, {x + 0.5, y + 0.5});
      if (!view_contains(c, q)) continue;
      std::uint8_t* p = out.pixel(x, y);
      sample_bilinear(view, q, p);
      if (x < half && x + half < c.raw_width) std::copy_n(p, 3, out.pixel(x + half, y));
    }
  }
}

void crop_view_from_raw(const Calibration& c, ConstImageView raw, ImageRGB8& view) {
  resample_area(raw, c.crop_x, c.crop_y, c.crop_width, c.crop_height, c.view_width, c.view_height, view);
}

}  // namespace gp::prompt
