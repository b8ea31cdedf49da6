// Task T2's planner (sim/operator.h).
#include "sim/operator.h"

namespace gp::sim::detail {

// T2: stack cubes in order
void plan_t2(TaskPlan& plan, Operator& op) {
  Rng& rng = op.rng();
  plan.instruction = "stack cubes in order: yellow first, then purple";
  const auto pts = op.scatter(3, -0.30, 0.30, 0.0, 0.40, 0.18);
  const double hs = 0.03;
  for (int i = 0; i < 2; ++i) {
    Body b;
    b.name = i == 0 ? "yellow_cube" : "purple_cube";
    b.kind = "cube";
    b.colour = i == 0 ? kYellow : kPurple;
    b.pos = pts[i];
    b.size = hs;
    b.height = 2 * hs;
    b.yaw = rng.uniform(-0.6, 0.6);
    op.bodies->push_back(b);
  }
  const Vec3 ring = pts[2];
  op.record_placements();
  plan.placements.push_back({"ring", ring});
  op.fixate_point(0.0, ring, "ring");
  // A cube on the other side of the ring from its arm is handed over between the arms.
  int handoffs = 0;
  for (int i = 0; i < 2; ++i) {
    const Vec3 place{ring.x, ring.y, i * 2 * hs};
    const int a = arm_for((*op.bodies)[i].pos);
    const std::string label = i == 0 ? "ring" : "ring (on yellow)";
    const bool far_side = std::abs(ring.x) > 0.08 && arm_for(ring) != a;
    if (far_side) {
      op.handoff_place(a, i, place, place, label, op.opt_.leads.other_grasp, op.opt_.leads.other_release);
      ++handoffs;
    } else {
      op.pick_place(a, i, place, place, label, op.opt_.leads.other_grasp, op.opt_.leads.other_release);
      op.go_rest(a);
    }
  }
  plan.params["handoffs"] = handoffs;
  Fixture ring_fixture = make_fixture("ring", "ring", ring);
  ring_fixture.radius = 0.065;
  ring_fixture.rim = kRingRed;
  op.set_scene({ring_fixture});
  op.finish(rng.uniform(0.8, 1.5));
}

}  // namespace gp::sim::detail
