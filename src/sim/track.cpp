#include <algorithm>
#include <cmath>

#include "sim/plan.h"

namespace gp::sim {

double min_jerk(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
}

ArmTrack::ArmTrack(Vec3 rest, double yaw) : pos_(rest), yaw_(yaw) {}

void ArmTrack::hold_until(double t) { free_t_ = std::max(free_t_, t); }

void ArmTrack::move(Vec3 to, double duration, double hump) { move(to, duration, hump, yaw_); }

void ArmTrack::move(Vec3 to, double duration, double hump, double yaw_to) {
  Segment s;
  s.t0 = free_t_;
  s.t1 = free_t_ + std::max(duration, 1e-3);
  s.p0 = pos_;
  s.p1 = to;
  s.hump = hump;
  s.yaw0 = yaw_;
  s.yaw1 = yaw_to;
  s.g0 = s.g1 = grip_;
  segs_.push_back(s);
  pos_ = to;
  yaw_ = yaw_to;
  free_t_ = s.t1;
}

void ArmTrack::follow(std::function<Vec3(double)> path, double duration, double yaw_to) {
  Segment s;
  s.t0 = free_t_;
  s.t1 = free_t_ + std::max(duration, 1e-3);
  s.p0 = path(0.0);
  s.p1 = path(1.0);
  s.yaw0 = yaw_;
  s.yaw1 = yaw_to;
  s.g0 = s.g1 = grip_;
  s.path = std::move(path);
  segs_.push_back(s);
  pos_ = s.p1;
  yaw_ = yaw_to;
  free_t_ = s.t1;
}

double ArmTrack::grip(double to, double duration) {
  Segment s;
  s.t0 = free_t_;
  s.t1 = free_t_ + std::max(duration, 1e-3);
  s.p0 = s.p1 = pos_;
  s.yaw0 = s.yaw1 = yaw_;
  s.g0 = grip_;
  s.g1 = to;
  segs_.push_back(s);
  grip_ = to;
  free_t_ = s.t1;
  return 0.5 * (s.t0 + s.t1);  // the smooth profile crosses half way at mid-time
}

ArmTrack::Sample ArmTrack::at(double t) const {
  Sample out;
  if (segs_.empty()) {
    out.tip = pos_;
    out.yaw = yaw_;
    out.gripper = grip_;
    return out;
  }
  // Segments are contiguous or separated by holds; find the last one starting at or before t.
  auto it = std::upper_bound(segs_.begin(), segs_.end(), t, [](double v, const Segment& s) { return v < s.t0; });
  if (it == segs_.begin()) {
    const Segment& s = segs_.front();
    out.tip = s.p0;
    out.yaw = s.yaw0;
    out.gripper = s.g0;
    return out;
  }
  const Segment& s = *(it - 1);
  const double lin = std::clamp((t - s.t0) / (s.t1 - s.t0), 0.0, 1.0);
  const double e = min_jerk(lin);
  if (s.path) {
    out.tip = s.path(lin);
  } else {
    out.tip = lerp(s.p0, s.p1, e);
    out.tip.z += s.hump * std::sin(3.14159265358979323846 * e);
  }
  out.yaw = s.yaw0 + (s.yaw1 - s.yaw0) * e;
  out.gripper = s.g0 + (s.g1 - s.g0) * e;
  return out;
}

}  // namespace gp::sim
