#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "core/error.h"
#include "core/kalman.h"

namespace gp {
namespace {

using Step = ConstantVelocityKalman::Step;

// Reference filter with textbook (non-Joseph) covariance update and generic 4x4 algebra.
struct ReferenceKf {
  double x[4];
  double p[4][4];
  KalmanConfig c;
  void predict(double dt) {
    const double f[4][4] = {{1, 0, dt, 0}, {0, 1, 0, dt}, {0, 0, 1, 0}, {0, 0, 0, 1}};
    double nx[4] = {};
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) nx[i] += f[i][j] * x[j];
    double fp[4][4] = {}, np[4][4] = {};
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 4; ++k) fp[i][j] += f[i][k] * p[k][j];
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 4; ++k) np[i][j] += fp[i][k] * f[j][k];
    const double q = c.sigma_a * c.sigma_a;
    // G = [dt^2/2, dt]^T per axis, Q = G G^T sigma_a^2.
    const double g[4][2] = {{dt * dt / 2, 0}, {0, dt * dt / 2}, {dt, 0}, {0, dt}};
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) np[i][j] += q * (g[i][0] * g[j][0] + g[i][1] * g[j][1]);
    for (int i = 0; i < 4; ++i) {
      x[i] = nx[i];
      for (int j = 0; j < 4; ++j) p[i][j] = np[i][j];
    }
  }
  void update(double zx, double zy) {
    const double s[2][2] = {{p[0][0] + c.r_x, p[0][1]}, {p[1][0], p[1][1] + c.r_y}};
    const double det = s[0][0] * s[1][1] - s[0][1] * s[1][0];
    const double si[2][2] = {{s[1][1] / det, -s[0][1] / det}, {-s[1][0] / det, s[0][0] / det}};
    double k[4][2];
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 2; ++j) k[i][j] = p[i][0] * si[0][j] + p[i][1] * si[1][j];
    const double y0 = zx - x[0], y1 = zy - x[1];
    for (int i = 0; i < 4; ++i) x[i] += k[i][0] * y0 + k[i][1] * y1;
    double np[4][4];
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) np[i][j] = p[i][j] - k[i][0] * p[0][j] - k[i][1] * p[1][j];
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) p[i][j] = np[i][j];
  }
};

TEST(Kalman, DefaultsArePaper) {
  KalmanConfig c;
  EXPECT_EQ(c.r_x, 16);
  EXPECT_EQ(c.r_y, 9);
  EXPECT_EQ(c.sigma_a, 800);
  EXPECT_EQ(c.gate_px, 200);
  EXPECT_EQ(c.max_coast, 10);
}

TEST(Kalman, MatchesReferenceFilterWithVariableDt) {
  ConstantVelocityKalman kf;
  ReferenceKf ref{{500, 700, 0, 0}, {}, KalmanConfig{}};
  ref.p[0][0] = ref.p[1][1] = ref.c.init_pos_var;
  ref.p[2][2] = ref.p[3][3] = ref.c.init_vel_var;
  ASSERT_EQ(kf.step(0.0, Vec2{500, 700}), Step::kInitialized);
  const std::vector<double> dts = {0.033, 0.021, 0.05, 0.033, 0.1, 0.029};
  double t = 0;
  for (std::size_t i = 0; i < dts.size(); ++i) {
    t += dts[i];
    const Vec2 z{500 + 800 * t + (i % 2 ? 3 : -2), 700 - 300 * t + (i % 3 ? 1 : -2)};
    ASSERT_EQ(kf.step(dts[i], z), Step::kAccepted);
    ref.predict(dts[i]);
    ref.update(z.x, z.y);
    for (int k = 0; k < 4; ++k) ASSERT_NEAR(kf.state()[k], ref.x[k], 1e-6 * (1 + std::abs(ref.x[k])));
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b)
        ASSERT_NEAR(kf.covariance()[4 * a + b], ref.p[a][b], 1e-6 * (1 + std::abs(ref.p[a][b])));
  }
  // Covariance stays symmetric.
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b) EXPECT_DOUBLE_EQ(kf.covariance()[4 * a + b], kf.covariance()[4 * b + a]);
}

TEST(Kalman, ProcessNoiseUsesActualDt) {
  // One coasting step from the initial covariance: P' = F P0 F^T + Q(dt).
  for (double dt : {0.01, 0.033, 0.2}) {
    ConstantVelocityKalman kf;
    kf.step(0.0, Vec2{10, 10});
    ASSERT_EQ(kf.step(dt, std::nullopt), Step::kCoasted);
    const KalmanConfig c;
    const double q = c.sigma_a * c.sigma_a;
    const auto& p = kf.covariance();
    EXPECT_NEAR(p[0], c.init_pos_var + dt * dt * c.init_vel_var + q * std::pow(dt, 4) / 4, 1e-9);
    EXPECT_NEAR(p[2], dt * c.init_vel_var + q * std::pow(dt, 3) / 2, 1e-9);
    EXPECT_NEAR(p[10], c.init_vel_var + q * dt * dt, 1e-6);
    EXPECT_NEAR(p[1], 0.0, 1e-12);
  }
}

// A constant-velocity ball seen at jittered frame intervals with detector noise (std 4, 3 px).
struct TrackResult {
  double mean_err, max_err;
};
TrackResult run_track(unsigned seed, int trials) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nx(0.0, 4.0), ny(0.0, 3.0);
  std::uniform_real_distribution<double> jitter(0.025, 0.045);
  std::uniform_real_distribution<double> speed(-1200, 1200);
  double sum = 0, mx = 0;
  for (int trial = 0; trial < trials; ++trial) {
    const double vx = speed(rng), vy = speed(rng) / 2;
    const Vec2 p0{1080 + speed(rng) / 4, 1080 + speed(rng) / 4};
    ConstantVelocityKalman kf;
    double t = 0, dt = 0;
    for (int i = 0; i < 45; ++i) {  // about 1.5 s of track
      kf.step(dt, Vec2{p0.x + vx * t + nx(rng), p0.y + vy * t + ny(rng)});
      dt = jitter(rng);
      t += dt;
    }
    t -= dt;
    const Vec2 pred = kf.predict(0.541);
    const double ex = pred.x - (p0.x + vx * (t + 0.541)), ey = pred.y - (p0.y + vy * (t + 0.541));
    const double e = std::hypot(ex, ey);
    sum += e;
    mx = std::max(mx, e);
  }
  return {sum / trials, mx};
}

TEST(Kalman, PredictsNoisyConstantVelocityTrack541msAhead) {
  const TrackResult r = run_track(3, 200);
  std::printf("0.541 s extrapolation error over 200 tracks: mean %.2f px, max %.2f px (2160-px units)\n",
              r.mean_err, r.max_err);
  // Measured: mean 17.9 px, max 57.6 px. Holding the last position instead would be off by
  // |v| * 0.541 s, 360 px on average at these speeds (up to 1200 px/s).
  EXPECT_LT(r.mean_err, 25.0);
  EXPECT_LT(r.max_err, 80.0);
}

TEST(Kalman, RejectsJumpOf300px) {
  ConstantVelocityKalman kf;
  double t = 0;
  kf.step(0, Vec2{1000, 1000});
  for (int i = 1; i <= 20; ++i) {
    t += 1.0 / 30;
    ASSERT_EQ(kf.step(1.0 / 30, Vec2{1000 + 300 * t, 1000}), Step::kAccepted);
  }
  const Vec2 before = kf.predict(1.0 / 30);
  t += 1.0 / 30;
  EXPECT_EQ(kf.step(1.0 / 30, Vec2{1000 + 300 * t, 1300}), Step::kRejected);  // a distractor 300 px away
  EXPECT_GT(kf.last_innovation_px(), 200.0);
  EXPECT_TRUE(kf.tracking());
  EXPECT_EQ(kf.coasted_frames(), 1);
  EXPECT_NEAR(kf.position().x, before.x, 1e-9);  // predicted only
  EXPECT_NEAR(kf.position().y, before.y, 1e-9);
  t += 1.0 / 30;
  EXPECT_EQ(kf.step(1.0 / 30, Vec2{1000 + 300 * t, 1000}), Step::kAccepted);
  EXPECT_EQ(kf.coasted_frames(), 0);
  // Just inside the gate is accepted.
  const Vec2 p = kf.predict(1.0 / 30);
  EXPECT_EQ(kf.step(1.0 / 30, Vec2{p.x, p.y + 199.0}), Step::kAccepted);
}

TEST(Kalman, EleventhMissingFrameDropsTrack) {
  ConstantVelocityKalman kf;
  EXPECT_EQ(kf.step(0.0, std::nullopt), Step::kIdle);
  EXPECT_FALSE(kf.tracking());
  EXPECT_TRUE(std::isnan(kf.predict(0.5).x));
  kf.step(0.0, Vec2{100, 100});
  kf.step(0.03, Vec2{110, 100});
  for (int i = 1; i <= 10; ++i) {
    ASSERT_EQ(kf.step(0.03, std::nullopt), Step::kCoasted) << "frame " << i;
    ASSERT_TRUE(kf.tracking());
    ASSERT_EQ(kf.coasted_frames(), i);
  }
  EXPECT_EQ(kf.step(0.03, std::nullopt), Step::kLost);
  EXPECT_FALSE(kf.tracking());
  EXPECT_TRUE(std::isnan(kf.position().x));
  EXPECT_EQ(kf.step(0.03, std::nullopt), Step::kIdle);
  EXPECT_EQ(kf.step(0.03, Vec2{500, 500}), Step::kInitialized);
  EXPECT_DOUBLE_EQ(kf.position().x, 500);
  EXPECT_DOUBLE_EQ(kf.velocity().x, 0);
}

TEST(Kalman, RejectionsCountAsCoasting) {
  ConstantVelocityKalman kf;
  kf.step(0.0, Vec2{100, 100});
  for (int i = 1; i <= 10; ++i) ASSERT_EQ(kf.step(0.03, Vec2{100, 400}), Step::kRejected);
  EXPECT_EQ(kf.step(0.03, Vec2{100, 400}), Step::kLost);
  // A coasting streak resets on an accepted measurement.
  kf.step(0.0, Vec2{100, 100});
  for (int i = 0; i < 9; ++i) kf.step(0.03, std::nullopt);
  EXPECT_EQ(kf.step(0.03, Vec2{100, 100}), Step::kAccepted);
  for (int i = 0; i < 10; ++i) ASSERT_EQ(kf.step(0.03, std::nullopt), Step::kCoasted);
}

TEST(Kalman, BadInputs) {
  ConstantVelocityKalman kf;
  kf.step(0.0, Vec2{1, 1});
  EXPECT_THROW(kf.step(-0.01, Vec2{1, 1}), UserError);
  EXPECT_THROW(kf.step(std::nan(""), Vec2{1, 1}), UserError);
  EXPECT_EQ(kf.step(0.03, Vec2{std::nan(""), 1}), Step::kCoasted);
  KalmanConfig c;
  c.r_x = 0;
  EXPECT_THROW(ConstantVelocityKalman{c}, UserError);
  c = {};
  c.max_coast = -1;
  EXPECT_THROW(ConstantVelocityKalman{c}, UserError);
  kf.reset();
  EXPECT_FALSE(kf.tracking());
}

}  // namespace
}  // namespace gp
