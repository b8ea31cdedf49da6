#include "core/heatmap.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"

namespace gp {
namespace {

// exp(-(centre_i - mu)^2 / (2 sigma^2)) over cells i, shifted by the smallest exponent and
// normalised to sum 1.
std::vector<double> gaussian_1d(double mu, double sigma, int n) {
  std::vector<double> e(static_cast<std::size_t>(n));
  double min_e = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    const double d = (i + 0.5) - mu;
    e[i] = d * d / (2.0 * sigma * sigma);
    min_e = std::min(min_e, e[i]);
  }
  double sum = 0.0;
  for (double& v : e) {
    v = std::exp(min_e - v);
    sum += v;
  }
  for (double& v : e) v /= sum;
  return e;
}

}  // namespace

void gaussian_target(Vec2 center, double sigma_cells, int width, int height, std::span<float> out) {
  if (!std::isfinite(center.x) || !std::isfinite(center.y)) {
    throw UserError("gaussian_target: centre must be finite, got (" + std::to_string(center.x) + ", " +
                    std::to_string(center.y) + ")");
  }
  if (!(sigma_cells > 0.0) || !std::isfinite(sigma_cells)) {
    throw UserError("gaussian_target: sigma must be a positive number of cells, got " +
                    std::to_string(sigma_cells));
  }
  if (width <= 0 || height <= 0) {
    throw UserError("gaussian_target: grid size must be positive, got " + std::to_string(width) + "x" +
                    std::to_string(height));
  }
  GP_CHECK(out.size() == static_cast<std::size_t>(width) * height,
           "output span must hold width*height floats");
  const std::vector<double> gx = gaussian_1d(center.x, sigma_cells, width);
  const std::vector<double> gy = gaussian_1d(center.y, sigma_cells, height);
  for (int r = 0; r < height; ++r) {
    float* row = out.data() + static_cast<std::size_t>(r) * width;
    for (int c = 0; c < width; ++c) row[c] = static_cast<float>(gy[r] * gx[c]);
  }
}

std::vector<float> gaussian_target(Vec2 center, double sigma_cells, int width, int height) {
  std::vector<float> out(static_cast<std::size_t>(std::max(0, width)) * std::max(0, height));
  gaussian_target(center, sigma_cells, width, height, out);
  return out;
}

void softmax_inplace(std::span<float> values) {
  if (values.empty()) return;
  float mx = -std::numeric_limits<float>::infinity();
  for (float v : values) mx = std::max(mx, v);
  if (mx == std::numeric_limits<float>::infinity() || mx == -std::numeric_limits<float>::infinity()) {
    // All mass on the maximal entries (+inf), or uniform if all are -inf.
    std::size_t count = 0;
    for (float v : values) count += (v == mx);
    const float share = 1.0f / static_cast<float>(count);
    for (float& v : values) v = (v == mx) ? share : 0.0f;
    return;
  }
  double sum = 0.0;
  for (float& v : values) {
    v = std::exp(v - mx);
    sum += v;
  }
  const float inv = static_cast<float>(1.0 / sum);
  for (float& v : values) v *= inv;
}

double peak_mass_3x3(std::span<const float> probs, int width, int height) {
  const GridPeak peak = find_peak(probs, width, height);
  if (peak.x < 0) return 0.0;
  double mass = 0.0;
  for (int y = std::max(0, peak.y - 1); y <= std::min(height - 1, peak.y + 1); ++y) {
    for (int x = std::max(0, peak.x - 1); x <= std::min(width - 1, peak.x + 1); ++x) {
      const float v = probs[static_cast<std::size_t>(y) * width + x];
      if (std::isfinite(v) && v > 0.0f) mass += v;
    }
  }
  return mass;
}

double target_peak_mass_3x3(double sigma_cells, int width, int height) {
  const std::vector<float> target =
      gaussian_target(Vec2{width / 2 + 0.5, height / 2 + 0.5}, sigma_cells, width, height);
  return peak_mass_3x3(target, width, height);
}

double heatmap_confidence(std::span<const float> probs, double sigma_cells, int width, int height) {
  const double reference = target_peak_mass_3x3(sigma_cells, width, height);
  return std::min(1.0, peak_mass_3x3(probs, width, height) / reference);
}

GridPeak find_peak(std::span<const float> values, int width, int height) {
  GP_CHECK(width > 0 && height > 0 && values.size() == static_cast<std::size_t>(width) * height,
           "heatmap span must hold width*height floats");
  constexpr float kInf = std::numeric_limits<float>::infinity();
  // NaN fails every comparison and +inf is excluded, so only finite values can win.
  std::size_t best = values.size();
  float best_v = -kInf;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const float v = values[i];
    if (v > best_v && v != kInf) {
      best = i;
      best_v = v;
    }
  }
  GridPeak peak;
  if (best == values.size()) return peak;  // no finite value (all NaN or +-inf)
  peak.x = static_cast<int>(best % width);
  peak.y = static_cast<int>(best / width);
  peak.value = best_v;
  return peak;
}

Vec2 soft_argmax_3x3(std::span<const float> probs, int width, int height) {
  const GridPeak peak = find_peak(probs, width, height);
  if (peak.x < 0) return {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  double sw = 0.0, sx = 0.0, sy = 0.0;
  for (int r = std::max(0, peak.y - 1); r <= std::min(height - 1, peak.y + 1); ++r) {
    for (int c = std::max(0, peak.x - 1); c <= std::min(width - 1, peak.x + 1); ++c) {
      const double w = probs[static_cast<std::size_t>(r) * width + c];
      if (!(w > 0.0) || !std::isfinite(w)) continue;
      sw += w;
      sx += w * (c + 0.5);
      sy += w * (r + 0.5);
    }
  }
  if (sw <= 0.0) return {peak.x + 0.5, peak.y + 0.5};
  return {sx / sw, sy / sw};
}

Ema::Ema(double alpha) : alpha_(alpha) {
  if (!(alpha > 0.0 && alpha <= 1.0))
    throw UserError("EMA alpha must be in (0, 1], got " + std::to_string(alpha));
}

Vec2 Ema::update(Vec2 sample) {
  if (std::isfinite(sample.x) && std::isfinite(sample.y)) {
    if (!value_) {
      value_ = sample;
    } else {
      value_->x = alpha_ * sample.x + (1.0 - alpha_) * value_->x;
      value_->y = alpha_ * sample.y + (1.0 - alpha_) * value_->y;
    }
  }
  if (!value_) return {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  return *value_;
}

GazeReading read_gaze(std::span<const float> probs, int width, int height, int frame_width, int frame_height,
                      double target_peak_mass) {
  GazeReading r;
  const Vec2 g = soft_argmax_3x3(probs, width, height);
  r.point = {g.x * frame_width / width, g.y * frame_height / height};
  r.peak_mass = peak_mass_3x3(probs, width, height);
  r.confidence = std::min(1.0, r.peak_mass / target_peak_mass);
  return r;
}

}  // namespace gp
