// Task T1's planner (sim/operator.h).
#include "sim/operator.h"

namespace gp::sim::detail {

// T1: stack bowls
void plan_t1(TaskPlan& plan, Operator& op, int variant) {
  Rng& rng = op.rng();
  const bool red = variant == 0;
  plan.instruction = red ? "stack red bowls" : "stack yellow bowls";
  const double r = 0.062, h = 0.05;
  auto add = [&](const std::string& name, Rgb c, Vec3 p) {
    Body b;
    b.name = name;
    b.kind = "bowl";
    b.colour = c;
    b.pos = p;
    b.size = r;
    b.height = h;
    op.bodies->push_back(b);
  };
  add("red_bowl_near", kRed, {-0.14 + rng.normal(0, 0.01), -0.02 + rng.normal(0, 0.01), 0});
  add("yellow_bowl_near", kYellow, {0.14 + rng.normal(0, 0.01), -0.02 + rng.normal(0, 0.01), 0});
  std::array<int, 4> colours = {0, 0, 1, 1};  // 0 red, 1 yellow
  for (int i = 3; i > 0; --i) std::swap(colours[i], colours[rng.index(i + 1)]);
  const double row_y = rng.uniform(0.28, 0.38);
  int nred = 0, nyellow = 0;
  for (int i = 0; i < 4; ++i) {
    const Vec3 p{-0.30 + 0.20 * i + rng.normal(0, 0.012), row_y + rng.normal(0, 0.02), 0};
    if (colours[i] == 0)
      add("red_bowl_far_" + std::to_string(++nred), kRed, p);
    else
      add("yellow_bowl_far_" + std::to_string(++nyellow), kYellow, p);
  }
  op.record_placements();
  plan.params["instructed_colour"] = red ? "red" : "yellow";
  plan.params["far_row_colours"] = nlohmann::json::array();
  for (int c : colours) plan.params["far_row_colours"].push_back(c == 0 ? "red" : "yellow");

  const int near = red ? 0 : 1;
  std::vector<int> picks;
  for (int i = 2; i < 6; ++i)
    if (((*op.bodies)[i].colour.r == kRed.r) == red) picks.push_back(i);
  if (rng.chance(0.5)) std::swap(picks[0], picks[1]);
  const Body& nb = (*op.bodies)[near];
  op.fixate_point(0.0, nb.top(nb.pos), nb.name);
  double stack_z = 0.0;
  for (int i : picks) {
    stack_z += 0.022;  // nested bowls rise by a rim
    const Vec3 place{nb.pos.x, nb.pos.y, stack_z};
    const Vec3 anchor = place + Vec3{0, 0, h};
    const int a = arm_for((*op.bodies)[i].pos);
    op.pick_place(a, i, place, anchor, nb.name + " (stack)", op.opt_.leads.other_grasp,
                  op.opt_.leads.other_release);
    op.go_rest(a);
  }
  op.set_scene({});
  op.finish(rng.uniform(0.8, 1.5));
}

}  // namespace gp::sim::detail
