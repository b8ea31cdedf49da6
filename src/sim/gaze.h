#pragma once
// Human-like gaze for the scripted operator, and the eye-tracker recording of it.
//
// simulate_gaze: the eyes arrive on fixation k's target at t_arrive (a saccade of duration
// base + per_deg * amplitude precedes it, with a smooth velocity profile), then follow the
// target (pursuit when it moves) with a constant per-fixation aiming offset plus fixational
// drift (an Ornstein-Uhlenbeck process). The tracker samples once per frame with white noise;
// blinks (Poisson onsets) and isolated dropouts give missing samples.
// filter_gaze: gp::ConstantVelocityKalman over the samples (missing ones coast), the paper's
// preprocessing; the output is always finite: before the first sample it holds the first
// sample, after a lost track the last estimate, until the next sample re-seeds the filter.
// All lengths are head-image pixels; model sizes are fractions of the image width.

#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

#include "core/image.h"
#include "sim/episode.h"
#include "sim/rng.h"

namespace gp::sim {

struct PixelFixation {
  double t_arrive = 0.0;
  std::function<Vec2(double)> target;  // head pixels at time t
};

struct GazeTrace {
  std::vector<Vec2> eye;       // true gaze per frame
  std::vector<Vec2> measured;  // tracker samples (noise added), meaningful where valid
  std::vector<std::uint8_t> valid;
  std::vector<std::pair<double, double>> blinks;  // [start, end) seconds
};

// `fixations` must be non-empty; they are used in order of t_arrive.
GazeTrace simulate_gaze(std::vector<PixelFixation> fixations, int frames, int fps, int width,
                        const GazeModel& model, Rng& rng);

std::vector<Vec2> filter_gaze(const std::vector<Vec2>& measured, const std::vector<std::uint8_t>& valid, int fps,
                              int width, const GazeFilter& config);

}  // namespace gp::sim
