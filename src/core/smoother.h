#pragma once
// Temporal filtering of a registered 2D gaze trace (paper `app:gaze_projection`: "Kalman-filter
// the resulting 2D gaze trace"), with blinks and tracker dropouts kept explicit.
//
// Three modes over one episode's samples (time t_s, optional measurement z):
//   kNone   positions are the measurements.
//   kKalman the causal filter: gp::ConstantVelocityKalman (core/kalman.h) stepped frame by
//           frame with the actual interval; the position is its filtered estimate.
//   kRts    the offline Rauch-Tung-Striebel smoother: the same forward filter, then a backward
//           pass over each track segment with the same constant-velocity model
//           (cv_transition / cv_process_noise below reproduce the filter's predict step
//           exactly; a test checks them against the filter itself).
// Gaps: a frame without a measurement (blink, dropout, registration failure) is never given
// an invented measurement. Its `measured` flag is false (export it as gaze_valid=false), and
// its position is the filter's coasted (kKalman) or smoothed (kRts) estimate while the track
// lives (at most KalmanConfig::max_coast frames); after the track is lost, and for kNone, the
// last estimate is held; frames before the first measurement take the first estimate; an
// episode with no measurement at all gets `fallback`. So every position is finite.
// Units: whatever the measurements are in; KalmanConfig's R, gate and sigma_a must be in the
// same units (the paper's are pixels of the 2160-px head crop).
// Pure functions, thread-safe.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/kalman.h"

namespace gp {

using Mat4 = std::array<double, 16>;   // row-major 4x4
using State4 = std::array<double, 4>;  // [x, y, vx, vy]

// The constant-velocity model of ConstantVelocityKalman for an interval dt_s:
// F = [[1,0,dt,0],[0,1,0,dt],[0,0,1,0],[0,0,0,1]],
// Q = sigma_a^2 [[dt^4/4, dt^3/2], [dt^3/2, dt^2]] per axis (x with vx, y with vy).
Mat4 cv_transition(double dt_s);
Mat4 cv_process_noise(double dt_s, double sigma_a);

enum class TraceFilter { kNone, kKalman, kRts };
// "none" | "kalman" | "rts"; throws gp::UserError naming the value otherwise.
TraceFilter parse_trace_filter(const std::string& name);
const char* to_string(TraceFilter filter);

struct FilteredTrace {
  std::vector<Vec2> position;  // finite, one per sample
  std::vector<bool> measured;  // the sample had a (finite) measurement
  std::vector<bool> tracked;   // a filter track covered this sample (kNone: == measured)
  int rejected = 0;            // measurements the filter's gate rejected (kept measured=true)
  int lost = 0;                // times the track was dropped after too many coasted frames
};

// t_s must be non-decreasing (throws gp::UserError naming the index otherwise); z.size() ==
// t_s.size().
FilteredTrace filter_trace(const std::vector<double>& t_s, const std::vector<std::optional<Vec2>>& z,
                           TraceFilter mode, const KalmanConfig& config = {}, Vec2 fallback = {0.0, 0.0});

// One Rauch-Tung-Striebel backward pass over a segment of filtered (posterior) states and
// covariances, where step k (k >= 1) predicted from k-1 with interval dt_s[k]. Returns the
// smoothed states; dt_s[0] is unused.
std::vector<State4> rts_smooth(const std::vector<State4>& filtered, const std::vector<Mat4>& filtered_cov,
                               const std::vector<double>& dt_s, double sigma_a);

}  // namespace gp
