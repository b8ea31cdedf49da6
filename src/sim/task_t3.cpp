// Task T3's planner (sim/operator.h).
#include "sim/operator.h"

namespace gp::sim::detail {

// T3: bus table
void plan_t3(TaskPlan& plan, Operator& op) {
  Rng& rng = op.rng();
  plan.instruction =
      "bus the table: place dishes, bowls, and cups into the bussing bin, and place trash into the trash bin";
  const bool bus_left = rng.chance(0.5);
  const Vec3 bus_bin{(bus_left ? -1 : 1) * 0.31 + rng.normal(0, 0.01), -0.17 + rng.normal(0, 0.01), 0};
  const Vec3 trash_bin{-bus_bin.x, -0.17 + rng.normal(0, 0.01), 0};
  const int n = 6 + rng.index(4);
  const auto pts = op.scatter(n, -0.34, 0.34, 0.02, 0.46, 0.135, {bus_bin, trash_bin}, 0.22);
  std::vector<std::string> kinds;
  const int ntrash = 2 + rng.index(n - 3);
  for (int i = 0; i < n; ++i) {
    if (i < ntrash)
      kinds.push_back("trash");
    else
      kinds.push_back(std::array<const char*, 3>{"plate", "bowl", "cup"}[(i - ntrash) % 3]);
  }
  for (int i = n - 1; i > 0; --i) std::swap(kinds[i], kinds[rng.index(i + 1)]);
  int counts[4] = {0, 0, 0, 0};
  for (int i = 0; i < n; ++i) {
    Body b;
    b.kind = kinds[i];
    b.pos = pts[i];
    b.yaw = rng.uniform(-kPi, kPi);
    if (b.kind == "plate") {
      b.colour = kWhite;
      b.size = 0.07;
      b.height = 0.02;
      b.name = "plate_" + std::to_string(++counts[0]);
    } else if (b.kind == "bowl") {
      b.colour = {70, 120, 200};
      b.size = 0.055;
      b.height = 0.05;
      b.name = "bowl_" + std::to_string(++counts[1]);
    } else if (b.kind == "cup") {
      b.colour = {50, 165, 150};
      b.size = 0.035;
      b.height = 0.08;
      b.name = "cup_" + std::to_string(++counts[2]);
    } else {
      static const Rgb kTrash[3] = {{140, 118, 92}, {200, 70, 45}, {60, 140, 55}};
      b.colour = kTrash[rng.index(3)];
      b.size = 0.035;
      b.height = 0.03;
      b.name = "trash_" + std::to_string(++counts[3]);
      const int m = 6 + rng.index(3);
      for (int k = 0; k < m; ++k) {
        const double ang = 2 * kPi * (k + rng.uniform(-0.2, 0.2)) / m;
        const double rad = rng.uniform(0.026, 0.04);
        b.outline.push_back({rad * std::cos(ang), rad * std::sin(ang), 0});
      }
    }
    op.bodies->push_back(b);
  }
  op.record_placements();
  plan.placements.push_back({"bussing_bin", bus_bin});
  plan.placements.push_back({"trash_bin", trash_bin});
  // The operator sweeps the table from one side to the other (the side drawn per episode).
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  const double sweep = rng.chance(0.5) ? 1.0 : -1.0;
  std::sort(order.begin(), order.end(), [&](int a, int b) { return sweep * pts[a].x < sweep * pts[b].x; });
  op.fixate_point(0.0, op.planned_top(order[0], 0.0), (*op.bodies)[order[0]].name);
  const Vec3 bin_top{0, 0, 0.06};
  for (int i : order) {
    const Body& b = (*op.bodies)[i];
    const bool trash = b.kind == "trash";
    const Vec3 bin = trash ? trash_bin : bus_bin;
    const Vec3 place{bin.x + rng.uniform(-0.045, 0.045), bin.y + rng.uniform(-0.03, 0.03), 0.004};
    const int a = arm_for(b.pos);
    op.pick_place(a, i, place, bin + bin_top, trash ? "trash_bin" : "bussing_bin", op.opt_.leads.t3_grasp,
                  op.opt_.leads.t3_release);
  }
  op.go_rest(kRightArm);
  op.go_rest(kLeftArm);
  op.set_scene({tray("bussing_bin", bus_bin, 0.12, 0.085, {85, 95, 115}, {125, 135, 155}),
                tray("trash_bin", trash_bin, 0.10, 0.085, {35, 75, 45}, {60, 105, 70})});
  op.finish(rng.uniform(0.8, 1.5));
}

}  // namespace gp::sim::detail
