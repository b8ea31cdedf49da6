#pragma once
// The things on the table, shared by the operator's planners (tasks.cpp) and the world
// (world.h): rigid objects, static fixtures and the towel, and how each is drawn.
//
// Units and frames as scene.h: metres, world frame, z up from the table top. An object's
// `base` is the centre of its bottom; its top is base + (0, 0, height). Yaw is radians CCW seen
// from above.

#include <array>
#include <string>
#include <vector>

#include "sim/scene.h"

namespace gp::sim {

// A rigid object's shape. kind: bowl, cube, plate, cup, trash, roll, ball. size is the radius
// (round kinds) or the half side (cube, trash).
struct ObjectShape {
  std::string name;
  std::string kind;
  Rgb colour;
  double height = 0.05;
  double size = 0.05;
  std::vector<Vec3> outline;  // trash footprint relative to the centre (metres)
};

void draw_object(const ObjectShape& shape, Vec3 base, double yaw, std::vector<Prim>& out);

// A static part of a scene. kind: "ring" (flat marker: centre, radius), "tray" (a bin: centre,
// half sizes hx, hy), "spindle" (a post on a base plate: centre = post axis at the table),
// "ramp" (the t6 ball ramp, fixed geometry).
struct Fixture {
  std::string name;
  std::string kind;
  Vec3 centre;
  double hx = 0.0, hy = 0.0;  // tray
  double radius = 0.0;        // ring
  Rgb rim, floor;             // tray colours
};

Fixture make_fixture(const std::string& name, const std::string& kind, Vec3 centre);
void draw_fixture(const Fixture& f, std::vector<Prim>& out);

// A square-meshed towel folded in a fixed sequence of stages (t4). Stage k's geometry (its fold
// line or rotation centre) is fixed when the towel is laid out; how far each stage has gone is
// a progress value in [0, 1] (0 = not started, 1 = done), so the same towel can be moved by a
// planned timeline or by grippers in the world.
struct TowelStage {
  bool fold = true;
  double fold_y = 0.0;  // fold line (world y); the far side (y > fold_y) is lifted over
  Vec3 centre;          // rotation centre
  double angle = 0.0;   // rotation (rad, CCW)
  double zmax = 0.0;    // highest layer before the stage
  // Where each arm takes the towel for this stage (table height) and where that point ends.
  std::array<Vec3, 2> grasp, dest;
  std::array<std::array<int, 2>, 2> node{};  // mesh node (iu, iv) each arm holds
};

struct Towel {
  static constexpr int kN = 8;  // quads per side
  static constexpr double kLayer = 0.004;
  Vec3 c0;
  double w = 0.46, h = 0.36;
  std::vector<TowelStage> stages;

  // Lays out the four stages of `tab:tasks`' T4 (fold, rotate, fold, fold) for the towel's c0, w, h.
  void lay_out();
  // Mesh node position when stage k has progressed progress[k] (missing entries count as 0).
  Vec3 point(int iu, int iv, const std::vector<double>& progress) const;
  void draw(const std::vector<double>& progress, std::vector<Prim>& out) const;
};

}  // namespace gp::sim
