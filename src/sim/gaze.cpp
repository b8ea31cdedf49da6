#include "sim/gaze.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/error.h"
#include "core/kalman.h"

namespace gp::sim {

namespace {

Vec2 add(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }

double smooth(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3.0 - 2.0 * u);
}

}  // namespace

GazeTrace simulate_gaze(std::vector<PixelFixation> fixations, int frames, int fps, int width,
                        const GazeModel& model, Rng& rng) {
  GP_CHECK(!fixations.empty(), "gaze needs at least one fixation");
  std::stable_sort(fixations.begin(), fixations.end(),
                   [](const PixelFixation& a, const PixelFixation& b) { return a.t_arrive < b.t_arrive; });
  const std::size_t n = fixations.size();
  std::vector<Vec2> offset(n);
  std::vector<double> sacc_start(n, -1e9);
  for (std::size_t k = 0; k < n; ++k)
    offset[k] = {rng.normal(0.0, model.fixation_offset_sd * width), rng.normal(0.0, model.fixation_offset_sd * width)};
  for (std::size_t k = 1; k < n; ++k) {
    const double a = fixations[k].t_arrive;
    const Vec2 from = add(fixations[k - 1].target(a), offset[k - 1]);
    const Vec2 to = add(fixations[k].target(a), offset[k]);
    const double amp_deg = std::hypot(to.x - from.x, to.y - from.y) / width * model.field_of_view_deg;
    const double dur = model.saccade_base_s + model.saccade_per_deg_s * amp_deg;
    sacc_start[k] = std::max(a - dur, fixations[k - 1].t_arrive);
  }

  GazeTrace out;
  const double duration = static_cast<double>(frames) / fps;
  for (double t = rng.exponential(1.0 / model.blink_rate_hz); t < duration;
       t += rng.exponential(1.0 / model.blink_rate_hz)) {
    const double len = rng.uniform(model.blink_min_s, model.blink_max_s);
    out.blinks.push_back({t, t + len});
    t += len;
  }

  const double dt = 1.0 / fps;
  const double decay = std::exp(-dt / model.drift_tau_s);
  const double drift_step = model.drift_sd * width * std::sqrt(1.0 - decay * decay);
  Vec2 drift{rng.normal(0.0, model.drift_sd * width), rng.normal(0.0, model.drift_sd * width)};
  std::size_t k = 0;
  std::size_t blink = 0;
  for (int i = 0; i < frames; ++i) {
    const double t = i * dt;
    drift = {drift.x * decay + rng.normal(0.0, drift_step), drift.y * decay + rng.normal(0.0, drift_step)};
    while (k + 1 < n && sacc_start[k + 1] <= t) ++k;
    Vec2 eye;
    if (k > 0 && t < fixations[k].t_arrive) {
      const double s0 = sacc_start[k];
      const Vec2 from = add(add(fixations[k - 1].target(s0), offset[k - 1]), drift);
      const Vec2 to = add(fixations[k].target(fixations[k].t_arrive), offset[k]);
      const double u = smooth((t - s0) / std::max(1e-6, fixations[k].t_arrive - s0));
      eye = {from.x + (to.x - from.x) * u, from.y + (to.y - from.y) * u};
    } else {
      eye = add(add(fixations[k].target(t), offset[k]), drift);
    }
    while (blink < out.blinks.size() && out.blinks[blink].second <= t) ++blink;
    const bool in_blink = blink < out.blinks.size() && out.blinks[blink].first <= t;
    const bool dropout = rng.chance(model.dropout_prob);
    const Vec2 noise{rng.normal(0.0, model.tracker_noise_sd * width), rng.normal(0.0, model.tracker_noise_sd * width)};
    out.eye.push_back(eye);
    out.valid.push_back(in_blink || dropout ? 0 : 1);
    out.measured.push_back(add(eye, noise));
  }
  return out;
}

std::vector<Vec2> filter_gaze(const std::vector<Vec2>& measured, const std::vector<std::uint8_t>& valid, int fps,
                              int width, const GazeFilter& config) {
  KalmanConfig kc;
  const double r = config.measurement_sd * width;
  kc.r_x = kc.r_y = r * r;
  kc.init_pos_var = r * r;
  kc.sigma_a = config.accel_sd * width;
  kc.gate_px = config.gate * width;
  kc.max_coast = config.max_coast;
  kc.init_vel_var = std::pow(0.5 * width, 2);
  ConstantVelocityKalman kf(kc);
  const double dt = 1.0 / fps;
  std::vector<Vec2> out(measured.size());
  std::optional<Vec2> last;
  for (std::size_t i = 0; i < measured.size(); ++i) {
    kf.step(dt, valid[i] ? std::optional<Vec2>(measured[i]) : std::nullopt);
    if (kf.tracking()) last = kf.position();
    if (last) out[i] = *last;
  }
  // Frames before the first sample hold the first estimate.
  std::size_t first = 0;
  while (first < out.size() && !(valid[first])) ++first;
  for (std::size_t i = 0; i < first && first < out.size(); ++i) out[i] = out[first];
  return out;
}

}  // namespace gp::sim
