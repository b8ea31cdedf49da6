// Task T5's planner (sim/operator.h).
#include "sim/operator.h"

namespace gp::sim::detail {

// T5: insert the roll onto the spindle
void plan_t5(TaskPlan& plan, Operator& op) {
  Rng& rng = op.rng();
  plan.instruction = "insert the toilet paper roll onto the spindle";
  const auto pts = op.scatter(2, -0.30, 0.30, 0.0, 0.38, 0.22);
  Body roll;
  roll.name = "roll";
  roll.kind = "roll";
  roll.colour = kWhite;
  roll.pos = pts[0];
  roll.size = 0.05;
  roll.height = 0.10;
  op.bodies->push_back(roll);
  const Vec3 spindle = pts[1];
  op.record_placements();
  plan.placements.push_back({"spindle", spindle + Vec3{0, 0, 0.13}});
  op.fixate_point(0.0, op.planned_top(0, 0.0), "roll");
  const Vec3 place = spindle + Vec3{0, 0, 0.012};
  const int a = arm_for(roll.pos);
  op.pick_place(a, 0, place, spindle + Vec3{0, 0, 0.13}, "spindle", op.opt_.leads.other_grasp,
                op.opt_.leads.other_release, 0.8);
  op.go_rest(a);
  op.set_scene({make_fixture("spindle", "spindle", spindle)});
  op.finish(rng.uniform(0.6, 1.0));
}

}  // namespace gp::sim::detail
