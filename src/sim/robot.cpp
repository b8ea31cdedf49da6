#include "sim/robot.h"

#include <algorithm>
#include <cmath>

namespace gp::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
const Rgb kLinkColour{70, 74, 84};
const Rgb kJointColour{40, 42, 48};
const Rgb kFingerColour{25, 25, 28};
}  // namespace

std::vector<std::string> joint_names() {
  static const char* kJoints[7] = {"waist",       "shoulder",     "elbow",  "forearm_roll",
                                   "wrist_angle", "wrist_rotate", "gripper"};
  std::vector<std::string> names;
  for (const char* side : {"right", "left"})
    for (const char* j : kJoints) names.push_back(std::string(side) + "_" + j);
  return names;
}

ArmGeometry arm_geometry(int arm) {
  ArmGeometry g;
  g.base = {arm == kRightArm ? 0.28 : -0.28, -0.40, 0.20};
  return g;
}

Vec3 rest_tip(int arm) { return {arm == kRightArm ? 0.26 : -0.26, -0.17, 0.22}; }

ArmJoints inverse_kinematics(const ArmGeometry& g, Vec3 tip, double yaw, double gripper, double roll) {
  const Vec3 w = tip + Vec3{0.0, 0.0, g.l3};
  const double dx = w.x - g.base.x, dy = w.y - g.base.y;
  const double phi = std::atan2(-dx, dy);
  const double r = std::hypot(dx, dy);
  const double h = w.z - g.base.z;
  double d = (r * r + h * h - g.l1 * g.l1 - g.l2 * g.l2) / (2.0 * g.l1 * g.l2);
  d = std::clamp(d, -1.0, 1.0);
  const double theta2 = -std::acos(d);
  const double theta1 =
      std::atan2(h, r) - std::atan2(g.l2 * std::sin(theta2), g.l1 + g.l2 * std::cos(theta2));
  ArmJoints j;
  j.q[0] = phi;
  j.q[1] = kPi / 2 - theta1;
  j.q[2] = -theta2;
  j.q[3] = roll;
  j.q[4] = -kPi / 2 - theta1 - theta2;
  double rho = yaw - phi;
  while (rho > kPi) rho -= 2 * kPi;
  while (rho < -kPi) rho += 2 * kPi;
  j.q[5] = rho;
  j.gripper = gripper;
  return j;
}

ArmPose forward_kinematics(const ArmGeometry& g, const ArmJoints& j) {
  const double phi = j.q[0];
  const double theta1 = kPi / 2 - j.q[1];
  const double theta2 = -j.q[2];
  const double alpha = theta1 + theta2;
  const double pitch = alpha + j.q[4];
  const Vec3 u{-std::sin(phi), std::cos(phi), 0.0};
  ArmPose p;
  p.shoulder = g.base;
  p.elbow =
      g.base + Vec3{g.l1 * std::cos(theta1) * u.x, g.l1 * std::cos(theta1) * u.y, g.l1 * std::sin(theta1)};
  p.wrist =
      p.elbow + Vec3{g.l2 * std::cos(alpha) * u.x, g.l2 * std::cos(alpha) * u.y, g.l2 * std::sin(alpha)};
  p.tip = p.wrist + Vec3{g.l3 * std::cos(pitch) * u.x, g.l3 * std::cos(pitch) * u.y, g.l3 * std::sin(pitch)};
  p.yaw = phi + j.q[5];
  p.gripper = j.gripper;
  return p;
}

ArmJoints joints_from_state(const std::array<double, kStateDim>& state, int arm) {
  ArmJoints j;
  const int o = arm * 7;
  for (int k = 0; k < 6; ++k) j.q[k] = state[o + k];
  j.gripper = state[o + 6];
  return j;
}

void joints_to_state(const ArmJoints& j, int arm, std::array<double, kStateDim>& state) {
  const int o = arm * 7;
  for (int k = 0; k < 6; ++k) state[o + k] = j.q[k];
  state[o + 6] = j.gripper;
}

void draw_arm(const ArmPose& pose, int arm, std::vector<Prim>& out) {
  const double layer = 20.0 + arm * 0.5;
  out.push_back(make_capsule(pose.shoulder, pose.elbow, 0.035, kLinkColour, layer, arm));
  out.push_back(make_circle(pose.elbow, 0.04, kJointColour, layer + 0.01));
  out.back().owner_arm = arm;
  out.push_back(make_capsule(pose.elbow, pose.wrist, 0.028, kLinkColour, layer + 0.02, arm));
  out.push_back(make_circle(pose.wrist, 0.034, kJointColour, layer + 0.03));
  out.back().owner_arm = arm;
  // Fingers: two short bars across the gripper's sideways axis, spread by the opening.
  const double c = std::cos(pose.yaw), s = std::sin(pose.yaw);
  const Vec3 side{c, s, 0.0};
  const Vec3 fwd{-s, c, 0.0};
  const double spread = 0.012 + 0.035 * std::clamp(pose.gripper, 0.0, 1.0);
  for (double sign : {-1.0, 1.0}) {
    const Vec3 base = pose.tip + Vec3{0, 0, 0.03} + (sign * spread) * side;
    out.push_back(
        make_capsule(base - 0.018 * fwd, base + 0.018 * fwd, 0.009, kFingerColour, layer + 0.04, arm));
  }
}

void draw_wrist_fingers(double gripper, ImageView out) {
  Canvas canvas(out);
  const double w = out.width, h = out.height;
  const double spread = (0.10 + 0.22 * std::clamp(gripper, 0.0, 1.0)) * w;
  for (double sign : {-1.0, 1.0}) {
    const Vec2 a{0.5 * w + sign * spread, h + 0.05 * h};
    const Vec2 b{0.5 * w + sign * (spread - 0.03 * w), 0.70 * h};
    canvas.capsule(a, b, 0.05 * w, kFingerColour);
  }
}

}  // namespace gp::sim
