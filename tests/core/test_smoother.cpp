#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/error.h"
#include "core/smoother.h"

namespace gp {
namespace {

TEST(Smoother, ModelMatricesMatchTheFiltersPredictStep) {
  KalmanConfig cfg;
  ConstantVelocityKalman filter(cfg);
  filter.step(0.0, Vec2{100, 200});
  filter.step(0.033, Vec2{104, 199});
  filter.step(0.034, Vec2{109, 197});
  const State4 x = filter.state();
  const Mat4 p = filter.covariance();
  const double dt = 0.0371;
  ConstantVelocityKalman coast = filter;
  ASSERT_EQ(coast.step(dt, std::nullopt), ConstantVelocityKalman::Step::kCoasted);
  const Mat4 f = cv_transition(dt);
  const Mat4 q = cv_process_noise(dt, cfg.sigma_a);
  for (int i = 0; i < 4; ++i) {
    double xi = 0;
    for (int j = 0; j < 4; ++j) xi += f[4 * i + j] * x[j];
    EXPECT_NEAR(coast.state()[i], xi, 1e-9);
  }
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      double pij = q[4 * i + j];
      for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) pij += f[4 * i + a] * p[4 * a + b] * f[4 * j + b];
      EXPECT_NEAR(coast.covariance()[4 * i + j], pij, 1e-9 * std::max(1.0, std::abs(pij)));
    }
  }
}

// With no process noise the model is a straight line, and the RTS smoother must reproduce the
// batch maximum-a-posteriori line: prior (z0, 0) with the filter's initial covariance, then the
// measurements 1..n-1 with variance r.
TEST(Smoother, RtsEqualsBatchLineFitWithoutProcessNoise) {
  KalmanConfig cfg;
  cfg.sigma_a = 0.0;
  cfg.gate_px = 1e9;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 4.0);
  std::vector<double> t;
  std::vector<std::optional<Vec2>> z;
  for (int k = 0; k < 40; ++k) {
    t.push_back(k / 30.0 + (k % 3) * 0.002);  // uneven intervals
    z.push_back(Vec2{500 + 90 * t.back() + noise(rng), 300 - 40 * t.back() + noise(rng)});
  }
  const FilteredTrace rts = filter_trace(t, z, TraceFilter::kRts, cfg);
  for (int axis = 0; axis < 2; ++axis) {
    const double r = axis == 0 ? cfg.r_x : cfg.r_y;
    // Normal equations for [p0, v]: A = P0^-1 + sum h h^T / r, b = P0^-1 m0 + sum h z / r.
    double a00 = 1.0 / cfg.init_pos_var, a01 = 0, a11 = 1.0 / cfg.init_vel_var;
    const double z0 = axis == 0 ? z[0]->x : z[0]->y;
    double b0 = z0 / cfg.init_pos_var, b1 = 0;
    for (std::size_t k = 1; k < t.size(); ++k) {
      const double dt = t[k] - t[0];
      const double zk = axis == 0 ? z[k]->x : z[k]->y;
      a00 += 1 / r;
      a01 += dt / r;
      a11 += dt * dt / r;
      b0 += zk / r;
      b1 += dt * zk / r;
    }
    const double det = a00 * a11 - a01 * a01;
    const double p0 = (a11 * b0 - a01 * b1) / det;
    const double v = (a00 * b1 - a01 * b0) / det;
    for (std::size_t k = 0; k < t.size(); ++k) {
      const double want = p0 + v * (t[k] - t[0]);
      const double got = axis == 0 ? rts.position[k].x : rts.position[k].y;
      EXPECT_NEAR(got, want, 1e-6) << "axis " << axis << " k " << k;
    }
  }
}

TEST(Smoother, SmoothingReducesErrorOnANoisyCurve) {
  KalmanConfig cfg;
  cfg.gate_px = 1e9;
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 8.0);
  std::vector<double> t;
  std::vector<Vec2> truth;
  std::vector<std::optional<Vec2>> z;
  for (int k = 0; k < 300; ++k) {
    t.push_back(k / 30.0);
    truth.push_back({1080 + 400 * std::sin(t.back()), 1080 + 300 * std::cos(0.7 * t.back())});
    z.push_back(Vec2{truth.back().x + noise(rng), truth.back().y + noise(rng)});
  }
  auto rmse = [&](const FilteredTrace& f) {
    double s = 0;
    for (std::size_t k = 30; k < t.size(); ++k)
      s += std::pow(f.position[k].x - truth[k].x, 2) + std::pow(f.position[k].y - truth[k].y, 2);
    return std::sqrt(s / (t.size() - 30));
  };
  const double raw = rmse(filter_trace(t, z, TraceFilter::kNone, cfg));
  const double kal = rmse(filter_trace(t, z, TraceFilter::kKalman, cfg));
  const double rts = rmse(filter_trace(t, z, TraceFilter::kRts, cfg));
  EXPECT_LT(kal, raw);
  EXPECT_LT(rts, kal);
}

TEST(Smoother, GapsAreMarkedAndCoastedNotInvented) {
  KalmanConfig cfg;
  cfg.max_coast = 5;
  std::vector<double> t;
  std::vector<std::optional<Vec2>> z;
  for (int k = 0; k < 40; ++k) {
    t.push_back(k / 30.0);
    const bool blink = (k >= 10 && k < 13) || (k >= 20 && k < 30);  // 3-frame blink, 10-frame dropout
    if (blink || k < 2) {
      z.push_back(std::nullopt);
    } else {
      z.push_back(Vec2{200 + 3.0 * k, 100 + 1.5 * k});
    }
  }
  const FilteredTrace kal = filter_trace(t, z, TraceFilter::kKalman, cfg);
  ConstantVelocityKalman ref(cfg);
  for (int k = 0; k < 40; ++k) {
    const auto step = ref.step(k == 0 ? 0.0 : t[k] - t[k - 1], z[k]);
    EXPECT_EQ(kal.measured[k], z[k].has_value()) << k;
    EXPECT_TRUE(std::isfinite(kal.position[k].x) && std::isfinite(kal.position[k].y)) << k;
    if (ref.tracking()) {
      EXPECT_DOUBLE_EQ(kal.position[k].x, ref.position().x) << k;  // coasted estimate in gaps
      EXPECT_DOUBLE_EQ(kal.position[k].y, ref.position().y) << k;
    }
    if (k == 25) {
      EXPECT_EQ(step, ConstantVelocityKalman::Step::kLost);
    }
  }
  EXPECT_EQ(kal.lost, 1);
  // Leading gap takes the first estimate; after the loss the last coasted estimate is held.
  EXPECT_DOUBLE_EQ(kal.position[0].x, kal.position[2].x);
  EXPECT_FALSE(kal.tracked[27]);
  EXPECT_DOUBLE_EQ(kal.position[27].x, kal.position[24].x);
  // Raw mode holds the last measurement through gaps.
  const FilteredTrace none = filter_trace(t, z, TraceFilter::kNone, cfg);
  EXPECT_DOUBLE_EQ(none.position[11].x, z[9]->x);
  EXPECT_DOUBLE_EQ(none.position[15].x, z[15]->x);
  // RTS keeps the same marks and stays finite.
  const FilteredTrace rts = filter_trace(t, z, TraceFilter::kRts, cfg);
  for (int k = 0; k < 40; ++k) {
    EXPECT_EQ(rts.measured[k], kal.measured[k]);
    EXPECT_EQ(rts.tracked[k], kal.tracked[k]);
    EXPECT_TRUE(std::isfinite(rts.position[k].x));
  }
}

TEST(Smoother, EmptyOfMeasurementsUsesFallback) {
  const FilteredTrace f = filter_trace({0.0, 0.1, 0.2}, {std::nullopt, std::nullopt, std::nullopt},
                                       TraceFilter::kRts, {}, {112, 112});
  for (const Vec2& p : f.position) {
    EXPECT_EQ(p.x, 112);
    EXPECT_EQ(p.y, 112);
  }
}

TEST(Smoother, RejectsBadInput) {
  EXPECT_THROW(filter_trace({0.0, 0.2, 0.1}, {Vec2{}, Vec2{}, Vec2{}}, TraceFilter::kKalman), UserError);
  EXPECT_THROW(parse_trace_filter("ema"), UserError);
  EXPECT_EQ(parse_trace_filter("rts"), TraceFilter::kRts);
}

}  // namespace
}  // namespace gp
