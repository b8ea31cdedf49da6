#pragma once
// Bimanual ALOHA-like arms: joint layout, kinematics and drawing.
//
// Layout of the 14-D observation.state / action (openpi's ALOHA converter order, right arm
// first): per arm [waist, shoulder, elbow, forearm_roll, wrist_angle, wrist_rotate, gripper],
// right = indices 0..6, left = 7..13. The six arm joints are radians; the gripper is the
// normalised opening in [0, 1] (1 open, 0 closed), as in ALOHA's normalised gripper position.
//
// Kinematic model (world frame of scene.h), per arm, from its shoulder at `base`:
//   waist     phi: yaw of the arm's vertical plane, 0 = facing +y, positive turns toward -x;
//   shoulder  s:   upper-arm elevation theta1 = pi/2 - s (0 = upper arm vertical);
//   elbow     e:   forearm angle relative to the upper arm, theta2 = -e (positive e bends down);
//   wrist_angle w: gripper pitch relative to the forearm (the operator keeps the gripper
//                  pointing down: w = -pi/2 - theta1 - theta2);
//   forearm_roll:  carried as a small tremor around 0; it does not move the tip in this model;
//   wrist_rotate rho: gripper yaw about its own axis; the gripper's world yaw is phi + rho.
// forward_kinematics() is the inverse of inverse_kinematics() for reachable tips, and the
// rendered arm is always drawn from forward_kinematics(state).

#include <array>
#include <string>
#include <vector>

#include "sim/scene.h"

namespace gp::sim {

constexpr int kRightArm = 0;
constexpr int kLeftArm = 1;
constexpr int kStateDim = 14;

// "right_waist", ..., "left_gripper" (14 names, state order).
std::vector<std::string> joint_names();

struct ArmGeometry {
  Vec3 base;         // shoulder joint position
  double l1 = 0.5;   // upper arm
  double l2 = 0.5;   // forearm
  double l3 = 0.10;  // wrist joint to fingertip centre
};

ArmGeometry arm_geometry(int arm);
// Where each fingertip rests between tasks (and where every episode starts).
Vec3 rest_tip(int arm);  // right arm at x > 0, left at x < 0, behind the table edge

struct ArmJoints {
  std::array<double, 6> q{};  // waist, shoulder, elbow, forearm_roll, wrist_angle, wrist_rotate
  double gripper = 1.0;
};

struct ArmPose {
  Vec3 shoulder, elbow, wrist, tip;
  double yaw = 0.0;      // gripper yaw in the world (rad)
  double gripper = 1.0;  // opening [0, 1]
};

// Joints placing the fingertip centre at `tip` with the gripper pointing down at world `yaw`.
// Unreachable tips are approached as closely as the links allow (the arm stretches).
ArmJoints inverse_kinematics(const ArmGeometry& g, Vec3 tip, double yaw, double gripper, double roll = 0.0);
ArmPose forward_kinematics(const ArmGeometry& g, const ArmJoints& j);

ArmJoints joints_from_state(const std::array<double, kStateDim>& state, int arm);
void joints_to_state(const ArmJoints& j, int arm, std::array<double, kStateDim>& state);

// Link, wrist and finger primitives of one arm (owner_arm = arm), drawn above the table objects.
void draw_arm(const ArmPose& pose, int arm, std::vector<Prim>& out);
// The arm's own fingers as its wrist camera sees them (image-space overlay, pixels).
void draw_wrist_fingers(double gripper, ImageView out);

}  // namespace gp::sim
