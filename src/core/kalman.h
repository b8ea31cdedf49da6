#pragma once
// Constant-velocity Kalman filter for the future-position cue (paper `app:cue_baselines`).
//
// State [x, y, vx, vy]: position in pixels and velocity in pixels per second, in the paper's
// units (the 2160x2160 left-cropped head view; gp::make_position_cue converts frame pixels to
// these units so that R, the gate and sigma_a mean what the paper says). Measurement: [x, y].
//   R = diag(r_x, r_y) = diag(16, 9) px^2 (detector jitter, about 4 and 3 px std).
//   Process noise: discrete white-noise acceleration with std sigma_a = 800 px/s^2 and the
//   actual interval dt of each step, per axis  Q = sigma_a^2 [[dt^4/4, dt^3/2], [dt^3/2, dt^2]].
//   Gate: a measurement whose innovation z - H x_pred has Euclidean norm > gate_px (200) is
//   rejected and treated as missing.
//   Coasting: up to max_coast (10) consecutive missing or rejected frames are predicted only;
//   the next one (the 11th) drops the track. The next measurement then starts a new track.
//   Initialisation: x = [z, 0, 0], P = diag(init_pos_var, init_pos_var, init_vel_var,
//   init_vel_var).
// The covariance update uses the Joseph form. Not thread-safe.

#include <array>
#include <optional>

#include "core/image.h"

namespace gp {

struct KalmanConfig {
  double r_x = 16;        // measurement variance along x, px^2
  double r_y = 9;         // along y, px^2
  double sigma_a = 800;   // white-acceleration std, px/s^2
  double gate_px = 200;   // innovation gate, px
  int max_coast = 10;     // frames
  double init_pos_var = 16;       // px^2 (the detector's jitter)
  double init_vel_var = 1.0e6;    // (px/s)^2: 1000 px/s std, an unknown start velocity
};

class ConstantVelocityKalman {
 public:
  // Throws gp::UserError for non-positive variances, negative gate or max_coast.
  explicit ConstantVelocityKalman(KalmanConfig config = {});

  enum class Step {
    kInitialized,  // no track before; the measurement started one
    kAccepted,     // predicted by dt, then updated with the measurement
    kRejected,     // measurement outside the gate: predicted only (counts as coasting)
    kCoasted,      // no measurement: predicted only
    kLost,         // coasting limit passed: the track was dropped (tracking() is false)
    kIdle,         // no track and no measurement
  };

  // One frame: `dt_s` is the actual interval since the previous step (ignored when no track
  // exists; throws gp::UserError when negative or not finite). A measurement with a non-finite
  // coordinate counts as missing.
  Step step(double dt_s, std::optional<Vec2> measurement);

  bool tracking() const { return tracking_; }
  // Filtered position / velocity (px, px/s). {NaN, NaN} when not tracking.
  Vec2 position() const;
  Vec2 velocity() const;
  // Constant-velocity extrapolation position + velocity * horizon_s; {NaN, NaN} when not
  // tracking.
  Vec2 predict(double horizon_s) const;
  // Consecutive frames coasted (missing or rejected) since the last accepted measurement.
  int coasted_frames() const { return coast_; }
  // The innovation norm of the last step that had a measurement and a track (px), else NaN.
  double last_innovation_px() const { return last_innovation_; }
  void reset();

  const std::array<double, 4>& state() const { return x_; }
  // Row-major 4x4 state covariance P.
  const std::array<double, 16>& covariance() const { return p_; }
  const KalmanConfig& config() const { return config_; }

 private:
  void predict_in_place(double dt_s);

  KalmanConfig config_;
  bool tracking_ = false;
  int coast_ = 0;
  double last_innovation_;
  std::array<double, 4> x_{};
  std::array<double, 16> p_{};
};

}  // namespace gp
