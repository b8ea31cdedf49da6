#include "core/smoother.h"

#include <cmath>
#include <string>
#include <utility>

#include "core/error.h"

namespace gp {
namespace {

Mat4 mat_mul(const Mat4& a, const Mat4& b) {
  Mat4 c{};
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k)
      for (int j = 0; j < 4; ++j) c[4 * i + j] += a[4 * i + k] * b[4 * k + j];
  return c;
}

Mat4 mat_transpose(const Mat4& a) {
  Mat4 t{};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) t[4 * j + i] = a[4 * i + j];
  return t;
}

State4 mat_vec(const Mat4& a, const State4& v) {
  State4 r{};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) r[i] += a[4 * i + j] * v[j];
  return r;
}

// Gauss-Jordan with partial pivoting; the prior covariance is symmetric positive definite.
Mat4 mat_inverse(Mat4 a) {
  Mat4 inv{};
  for (int i = 0; i < 4; ++i) inv[5 * i] = 1.0;
  for (int col = 0; col < 4; ++col) {
    int pivot = col;
    for (int r = col + 1; r < 4; ++r)
      if (std::abs(a[4 * r + col]) > std::abs(a[4 * pivot + col])) pivot = r;
    GP_CHECK(a[4 * pivot + col] != 0.0, "singular prior covariance in the RTS smoother");
    if (pivot != col) {
      for (int j = 0; j < 4; ++j) {
        std::swap(a[4 * col + j], a[4 * pivot + j]);
        std::swap(inv[4 * col + j], inv[4 * pivot + j]);
      }
    }
    const double d = a[4 * col + col];
    for (int j = 0; j < 4; ++j) {
      a[4 * col + j] /= d;
      inv[4 * col + j] /= d;
    }
    for (int r = 0; r < 4; ++r) {
      if (r == col) continue;
      const double f = a[4 * r + col];
      if (f == 0.0) continue;
      for (int j = 0; j < 4; ++j) {
        a[4 * r + j] -= f * a[4 * col + j];
        inv[4 * r + j] -= f * inv[4 * col + j];
      }
    }
  }
  return inv;
}

struct Segment {
  std::size_t first = 0;
  std::vector<State4> states;
  std::vector<Mat4> covs;
  std::vector<double> dts;
};

}  // namespace

Mat4 cv_transition(double dt) { return {1, 0, dt, 0, 0, 1, 0, dt, 0, 0, 1, 0, 0, 0, 0, 1}; }

Mat4 cv_process_noise(double dt, double sigma_a) {
  const double q = sigma_a * sigma_a;
  const double dt2 = dt * dt, dt3 = dt2 * dt, dt4 = dt3 * dt;
  Mat4 m{};
  for (int axis = 0; axis < 2; ++axis) {
    const int p = axis, v = axis + 2;
    m[4 * p + p] = q * dt4 / 4.0;
    m[4 * p + v] = q * dt3 / 2.0;
    m[4 * v + p] = q * dt3 / 2.0;
    m[4 * v + v] = q * dt2;
  }
  return m;
}

TraceFilter parse_trace_filter(const std::string& name) {
  if (name == "none") return TraceFilter::kNone;
  if (name == "kalman") return TraceFilter::kKalman;
  if (name == "rts") return TraceFilter::kRts;
  throw UserError("--filter: expected none, kalman or rts, got '" + name + "'");
}

const char* to_string(TraceFilter filter) {
  switch (filter) {
    case TraceFilter::kNone:
      return "none";
    case TraceFilter::kKalman:
      return "kalman";
    case TraceFilter::kRts:
      return "rts";
  }
  return "unknown";
}

std::vector<State4> rts_smooth(const std::vector<State4>& filtered, const std::vector<Mat4>& filtered_cov,
                               const std::vector<double>& dt_s, double sigma_a) {
  const std::size_t n = filtered.size();
  GP_CHECK(filtered_cov.size() == n && dt_s.size() == n, "rts_smooth: sizes differ");
  std::vector<State4> smoothed = filtered;
  if (n < 2) return smoothed;
  for (std::size_t k = n - 1; k-- > 0;) {
    const Mat4 f = cv_transition(dt_s[k + 1]);
    const State4 x_prior = mat_vec(f, filtered[k]);
    Mat4 p_prior = mat_mul(mat_mul(f, filtered_cov[k]), mat_transpose(f));
    const Mat4 q = cv_process_noise(dt_s[k + 1], sigma_a);
    for (int i = 0; i < 16; ++i) p_prior[i] += q[i];
    const Mat4 gain = mat_mul(mat_mul(filtered_cov[k], mat_transpose(f)), mat_inverse(p_prior));  // C_k
    State4 diff{};
    for (int i = 0; i < 4; ++i) diff[i] = smoothed[k + 1][i] - x_prior[i];
    const State4 corr = mat_vec(gain, diff);
    for (int i = 0; i < 4; ++i) smoothed[k][i] = filtered[k][i] + corr[i];
  }
  return smoothed;
}

FilteredTrace filter_trace(const std::vector<double>& t_s, const std::vector<std::optional<Vec2>>& z,
                           TraceFilter mode, const KalmanConfig& config, Vec2 fallback) {
  const std::size_t n = t_s.size();
  GP_CHECK(z.size() == n, "filter_trace: t_s and z sizes differ");
  for (std::size_t k = 0; k < n; ++k) {
    if (!std::isfinite(t_s[k]) || (k > 0 && t_s[k] < t_s[k - 1])) {
      throw UserError("gaze trace: timestamp " + std::to_string(t_s[k]) + " at sample " + std::to_string(k) +
                      " is not finite or goes back in time");
    }
  }
  FilteredTrace out;
  out.position.assign(n, Vec2{});
  out.measured.assign(n, false);
  out.tracked.assign(n, false);
  std::vector<std::optional<Vec2>> meas(n);
  for (std::size_t k = 0; k < n; ++k) {
    if (z[k] && std::isfinite(z[k]->x) && std::isfinite(z[k]->y)) {
      meas[k] = z[k];
      out.measured[k] = true;
    }
  }

  if (mode == TraceFilter::kNone) {
    for (std::size_t k = 0; k < n; ++k) {
      if (meas[k]) {
        out.position[k] = *meas[k];
        out.tracked[k] = true;
      }
    }
  } else {
    ConstantVelocityKalman filter(config);
    std::vector<Segment> segments;
    bool open = false;
    for (std::size_t k = 0; k < n; ++k) {
      const double dt = k == 0 ? 0.0 : t_s[k] - t_s[k - 1];
      const auto step = filter.step(dt, meas[k]);
      if (step == ConstantVelocityKalman::Step::kRejected) ++out.rejected;
      if (step == ConstantVelocityKalman::Step::kLost) ++out.lost;
      if (step == ConstantVelocityKalman::Step::kInitialized) open = false;
      if (!filter.tracking()) {
        open = false;
        continue;
      }
      if (!open) {
        segments.push_back({k, {}, {}, {}});
        open = true;
      }
      Segment& seg = segments.back();
      seg.states.push_back(filter.state());
      seg.covs.push_back(filter.covariance());
      seg.dts.push_back(dt);
    }
    for (const Segment& seg : segments) {
      const std::vector<State4> states =
          mode == TraceFilter::kRts ? rts_smooth(seg.states, seg.covs, seg.dts, config.sigma_a) : seg.states;
      for (std::size_t i = 0; i < states.size(); ++i) {
        out.position[seg.first + i] = {states[i][0], states[i][1]};
        out.tracked[seg.first + i] = true;
      }
    }
  }

  // Untracked frames: hold the last estimate; leading ones take the first; none: fallback.
  std::optional<Vec2> last;
  for (std::size_t k = 0; k < n; ++k) {
    if (out.tracked[k]) {
      last = out.position[k];
    } else if (last) {
      out.position[k] = *last;
    }
  }
  std::optional<Vec2> first;
  for (std::size_t k = 0; k < n; ++k) {
    if (out.tracked[k]) {
      first = out.position[k];
      break;
    }
  }
  for (std::size_t k = 0; k < n && !out.tracked[k]; ++k) out.position[k] = first ? *first : fallback;
  return out;
}

}  // namespace gp
