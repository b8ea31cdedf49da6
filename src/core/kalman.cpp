#include "core/kalman.h"

#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"

namespace gp {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using Mat4 = std::array<double, 16>;

Mat4 mul(const Mat4& a, const Mat4& b) {
  Mat4 c{};
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k)
      for (int j = 0; j < 4; ++j) c[4 * i + j] += a[4 * i + k] * b[4 * k + j];
  return c;
}

Mat4 transpose(const Mat4& a) {
  Mat4 t{};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) t[4 * j + i] = a[4 * i + j];
  return t;
}

}  // namespace

ConstantVelocityKalman::ConstantVelocityKalman(KalmanConfig config) : config_(config), last_innovation_(kNaN) {
  auto pos = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!pos(config_.r_x) || !pos(config_.r_y) || !pos(config_.init_pos_var) || !pos(config_.init_vel_var)) {
    throw UserError("kalman config: variances must be positive (r_x " + std::to_string(config_.r_x) + ", r_y " +
                    std::to_string(config_.r_y) + ", init_pos_var " + std::to_string(config_.init_pos_var) +
                    ", init_vel_var " + std::to_string(config_.init_vel_var) + ")");
  }
  if (!(config_.sigma_a >= 0.0) || !std::isfinite(config_.sigma_a)) {
    throw UserError("kalman config: sigma_a must be >= 0, got " + std::to_string(config_.sigma_a));
  }
  if (!(config_.gate_px > 0.0)) {
    throw UserError("kalman config: gate_px must be > 0, got " + std::to_string(config_.gate_px));
  }
  if (config_.max_coast < 0) {
    throw UserError("kalman config: max_coast must be >= 0, got " + std::to_string(config_.max_coast));
  }
}

void ConstantVelocityKalman::reset() {
  tracking_ = false;
  coast_ = 0;
  last_innovation_ = kNaN;
  x_ = {};
  p_ = {};
}

Vec2 ConstantVelocityKalman::position() const { return tracking_ ? Vec2{x_[0], x_[1]} : Vec2{kNaN, kNaN}; }
Vec2 ConstantVelocityKalman::velocity() const { return tracking_ ? Vec2{x_[2], x_[3]} : Vec2{kNaN, kNaN}; }

Vec2 ConstantVelocityKalman::predict(double horizon_s) const {
  if (!tracking_) return {kNaN, kNaN};
  return {x_[0] + x_[2] * horizon_s, x_[1] + x_[3] * horizon_s};
}

void ConstantVelocityKalman::predict_in_place(double dt) {
  x_[0] += dt * x_[2];
  x_[1] += dt * x_[3];
  const Mat4 f = {1, 0, dt, 0, 0, 1, 0, dt, 0, 0, 1, 0, 0, 0, 0, 1};
  Mat4 p = mul(mul(f, p_), transpose(f));
  const double q = config_.sigma_a * config_.sigma_a;
  const double dt2 = dt * dt, dt3 = dt2 * dt, dt4 = dt3 * dt;
  for (int axis = 0; axis < 2; ++axis) {
    const int pi = axis, vi = axis + 2;
    p[4 * pi + pi] += q * dt4 / 4.0;
    p[4 * pi + vi] += q * dt3 / 2.0;
    p[4 * vi + pi] += q * dt3 / 2.0;
    p[4 * vi + vi] += q * dt2;
  }
  p_ = p;
}

ConstantVelocityKalman::Step ConstantVelocityKalman::step(double dt_s, std::optional<Vec2> measurement) {
  if (measurement && !(std::isfinite(measurement->x) && std::isfinite(measurement->y))) measurement.reset();
  if (!tracking_) {
    last_innovation_ = kNaN;
    if (!measurement) return Step::kIdle;
    tracking_ = true;
    coast_ = 0;
    x_ = {measurement->x, measurement->y, 0.0, 0.0};
    p_ = {};
    p_[0] = p_[5] = config_.init_pos_var;
    p_[10] = p_[15] = config_.init_vel_var;
    return Step::kInitialized;
  }
  if (!std::isfinite(dt_s) || dt_s < 0.0) {
    throw UserError("kalman step: dt must be a finite interval >= 0 seconds, got " + std::to_string(dt_s));
  }
  predict_in_place(dt_s);
  bool rejected = false;
  if (measurement) {
    const double yx = measurement->x - x_[0];
    const double yy = measurement->y - x_[1];
    last_innovation_ = std::hypot(yx, yy);
    if (last_innovation_ > config_.gate_px) {
      rejected = true;
    } else {
      // S = H P H^T + R (the top-left 2x2 block plus R); K = P H^T S^-1 (the first two columns of P).
      const double s00 = p_[0] + config_.r_x, s01 = p_[1], s10 = p_[4], s11 = p_[5] + config_.r_y;
      const double det = s00 * s11 - s01 * s10;
      const double i00 = s11 / det, i01 = -s01 / det, i10 = -s10 / det, i11 = s00 / det;
      std::array<double, 8> k{};  // [4, 2]
      for (int r = 0; r < 4; ++r) {
        const double ph0 = p_[4 * r + 0], ph1 = p_[4 * r + 1];
        k[2 * r + 0] = ph0 * i00 + ph1 * i10;
        k[2 * r + 1] = ph0 * i01 + ph1 * i11;
      }
      for (int r = 0; r < 4; ++r) x_[r] += k[2 * r] * yx + k[2 * r + 1] * yy;
      // Joseph form: P = (I - K H) P (I - K H)^T + K R K^T.
      Mat4 a{};
      for (int r = 0; r < 4; ++r) {
        a[4 * r + r] = 1.0;
        a[4 * r + 0] -= k[2 * r + 0];
        a[4 * r + 1] -= k[2 * r + 1];
      }
      Mat4 p = mul(mul(a, p_), transpose(a));
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c)
          p[4 * r + c] += k[2 * r] * config_.r_x * k[2 * c] + k[2 * r + 1] * config_.r_y * k[2 * c + 1];
      p_ = p;
      coast_ = 0;
      return Step::kAccepted;
    }
  } else {
    last_innovation_ = kNaN;
  }
  ++coast_;
  if (coast_ > config_.max_coast) {
    reset();
    return Step::kLost;
  }
  return rejected ? Step::kRejected : Step::kCoasted;
}

}  // namespace gp
