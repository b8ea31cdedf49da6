#pragma once
// Gaze heatmaps on the predictor's output grid (paper `sec:method:predictor`,
// `sec:method:rendering`): the Gaussian training target, softmax, the 3x3 soft-argmax readout
// and causal EMA smoothing of the read-out point.
//
// Grids are row-major float arrays [height, width] (default 224x224, aligned with the policy's
// 224x224 head input). Grid coordinates follow core/image.h: cell (c, r) spans [c, c+1) x [r, r+1)
// and its centre is (c + 0.5, r + 0.5). A point in an image of size (W, H) maps to grid
// coordinates by scaling with (grid_w / W, grid_h / H), nothing else.
// All functions are pure and thread-safe; Ema is a small stateful object (not thread-safe).

#include <optional>
#include <span>
#include <vector>

#include "core/image.h"

namespace gp {

inline constexpr int kHeatmapSize = 224;
inline constexpr double kDefaultSigmaCells = 16.0;

// out[r * width + c] = exp(-|cell_centre(c, r) - center|^2 / (2 sigma^2)) / Z, Z making the sum 1
// (to float rounding). Computed separably and shifted before exponentiating, so centres far off
// the grid still give a finite, normalised map. `out` must hold width * height floats.
// Throws gp::UserError when center is not finite, sigma <= 0 or the sizes are not positive.
void gaussian_target(Vec2 center, double sigma_cells, int width, int height, std::span<float> out);
std::vector<float> gaussian_target(Vec2 center, double sigma_cells = kDefaultSigmaCells,
                                   int width = kHeatmapSize, int height = kHeatmapSize);

// In-place, numerically stable softmax over all of `values` (max subtracted, sum in double).
// +inf entries share all the mass; if every entry is -inf the result is uniform.
// NaN entries make the result unspecified.
void softmax_inplace(std::span<float> values);

struct GridPeak {
  int x = -1;          // column of the largest value, -1 if none is finite
  int y = -1;          // row
  float value = 0.0f;  // the largest value (0 if none)
};

// The largest finite value (first in row-major order on ties).
GridPeak find_peak(std::span<const float> values, int width, int height);

// Soft-argmax over the 3x3 neighbourhood of the peak: the argmax cell, then the mean of the
// cell centres of its 3x3 neighbourhood (clipped at the grid borders) weighted by their values
// (expected non-negative, e.g. probabilities; negative and non-finite weights count as 0).
// Returns grid coordinates. Returns the peak cell's centre if all weights are 0, and
// {NaN, NaN} if no value is finite (draw_crosshair then draws nothing).
Vec2 soft_argmax_3x3(std::span<const float> probs, int width = kHeatmapSize, int height = kHeatmapSize);

// Sum of `probs` over the 3x3 neighbourhood of the peak (find_peak; clipped at the borders),
// negative and non-finite values counting as 0. 0 when no value is finite.
double peak_mass_3x3(std::span<const float> probs, int width = kHeatmapSize, int height = kHeatmapSize);

// The 3x3 peak mass of a perfect prediction of a training target: gaussian_target() of
// `sigma_cells` centred on the centre cell of the grid. Off-centre targets (a gaze point between
// cell centres, or near a border) put at most this much there. sigma 16 on 224x224: ~0.0056.
// Throws gp::UserError when sigma <= 0.
double target_peak_mass_3x3(double sigma_cells, int width = kHeatmapSize, int height = kHeatmapSize);

// The predictor's confidence, in [0, 1] and comparable across runs whatever their sigma:
// peak_mass_3x3(probs) / target_peak_mass_3x3(sigma_cells), clipped to 1. A prediction as
// sharp as the training target scores about 1 (0.9 to 1 depending on where its centre falls in
// the cell); a flat map scores at most 9 / (W * H) / target mass (sigma 16: 0.03).
double heatmap_confidence(std::span<const float> probs, double sigma_cells, int width = kHeatmapSize,
                          int height = kHeatmapSize);

// The one readout of a predicted gaze map (training's evaluation, streaming, the benchmark):
// soft_argmax_3x3 in grid cells, scaled to the pixels of a frame_width x frame_height frame
// (x * frame_width / width, y * frame_height / height), with the 3x3 peak mass and the
// confidence min(1, peak mass / target_peak_mass) (target_peak_mass_3x3 of the run's sigma).
// Smoothing (Ema below) is the caller's, as it carries state across frames.
struct GazeReading {
  Vec2 point;  // frame pixels
  double peak_mass = 0.0;
  double confidence = 0.0;
};
GazeReading read_gaze(std::span<const float> probs, int width, int height, int frame_width, int frame_height,
                      double target_peak_mass);

// Causal exponential moving average of 2-D points: s_0 = p_0, s_t = alpha p_t + (1-alpha) s_{t-1}.
// Call reset() at every episode start. Non-finite samples are ignored (state unchanged).
class Ema {
 public:
  explicit Ema(double alpha = 0.2);  // throws gp::UserError unless 0 < alpha <= 1
  // Feeds one sample and returns the smoothed point ({NaN, NaN} if nothing finite seen yet).
  Vec2 update(Vec2 sample);
  void reset() { value_.reset(); }
  std::optional<Vec2> value() const { return value_; }
  double alpha() const { return alpha_; }

 private:
  double alpha_;
  std::optional<Vec2> value_;
};

}  // namespace gp
