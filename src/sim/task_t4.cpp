// Task T4's planner (sim/operator.h).
#include "sim/operator.h"

namespace gp::sim::detail {

// T4: fold towel
// The towel's stage geometry is objects.cpp's Towel; the plan times each stage [t0, t1] and moves
// it with a min-jerk profile, the grippers following the held nodes.
struct StageTimes {
  std::vector<std::pair<double, double>> t;
  std::vector<double> progress_at(double time) const {
    std::vector<double> p;
    for (const auto& [t0, t1] : t)
      p.push_back(time <= t0 ? 0.0 : min_jerk(std::min(1.0, (time - t0) / (t1 - t0))));
    return p;
  }
};

void plan_t4(TaskPlan& plan, Operator& op) {
  Rng& rng = op.rng();
  plan.instruction = "fold the towel";
  auto towel = std::make_shared<Towel>();
  towel->c0 = {rng.uniform(-0.04, 0.04), rng.uniform(0.12, 0.19), 0.0};
  towel->w = rng.uniform(0.42, 0.48);
  towel->h = rng.uniform(0.34, 0.38);
  towel->lay_out();
  plan.placements.push_back({"towel", towel->c0});
  auto times = std::make_shared<StageTimes>();
  const double s = op.slow();
  op.fixate_point(0.0, towel->c0, "towel");

  for (int k = 0; k < 4; ++k) {
    const TowelStage& st = towel->stages[k];
    const bool fold = st.fold;
    const Vec3 g_anchor = fold ? lerp(st.grasp[0], st.grasp[1], 0.5) : st.grasp[kRightArm];
    const Vec3 r_anchor = fold ? lerp(st.dest[0], st.dest[1], 0.5) : st.dest[kRightArm];
    const double lead_g = sample_lead(rng, op.opt_.leads.other_grasp);
    const double lead_r = sample_lead(rng, op.opt_.leads.other_release);
    const double d_desc = 0.5 * s, d_close = 0.4, d_open = 0.35;
    double arm_ready = 0.0;
    double t_reach[2];
    for (int a = 0; a < 2; ++a) {
      t_reach[a] = std::clamp(0.7 + 1.2 * dist_xy(op.arm(a).end_position(), st.grasp[a]), 1.0, 2.0) * s;
      arm_ready = std::max(arm_ready, op.arm(a).free_time() + t_reach[a] + d_desc + 0.5 * d_close);
    }
    const double tg = std::max(op.gaze_free() + lead_g, arm_ready);
    const double move_s = (fold ? rng.uniform(2.4, 3.2) : rng.uniform(2.0, 2.6)) * s;
    const double t0 = tg + 0.5 * d_close + 0.15;
    const double t1 = t0 + move_s;
    const double tr = t1 + 0.25 + 0.5 * d_open;
    times->t.push_back({t0, t1});
    auto node_at = [towel, times](std::array<int, 2> nd, double t) {
      return towel->point(nd[0], nd[1], times->progress_at(t));
    };
    for (int a = 0; a < 2; ++a) {
      ArmTrack& tr_a = op.arm(a);
      const auto nd = st.node[a];
      const Vec3 grasp = node_at(nd, t0) + Vec3{0, 0, 0.012};
      tr_a.hold_until(tg - 0.5 * d_close - d_desc - t_reach[a]);
      tr_a.move(grasp + Vec3{0, 0, 0.08}, t_reach[a], 0.0, rng.normal(0.0, 0.2));
      tr_a.move(grasp, d_desc);
      const double tga = tr_a.grip(0.0, d_close);
      tr_a.hold_until(t0);
      tr_a.follow(
          [node_at, nd, t0, t1](double u) {
            return node_at(nd, t0 + u * (t1 - t0)) + Vec3{0, 0, 0.012};
          },
          t1 - t0, tr_a.end_yaw() + (fold ? 0.0 : kPi / 2));
      tr_a.hold_until(tr - 0.5 * d_open);
      const double tra = tr_a.grip(1.0, d_open);
      tr_a.move(tr_a.end_position() + Vec3{0, 0, 0.10}, 0.5 * s);
      const bool anchored = fold || a == kRightArm;
      plan.events.push_back(
          {"grasp", a, tga, g_anchor, anchored ? lead_g : -1.0, fold ? "towel far edge" : "towel side"});
      plan.events.push_back({"release", a, tra, r_anchor, anchored ? lead_r : -1.0,
                             fold ? "towel near edge" : "towel side (rotated)"});
    }
    op.fixate_point(tg - lead_g, g_anchor, fold ? "towel far edge" : "towel side");
    std::function<Vec3(double)> moving;
    const auto n0 = st.node[0], n1 = st.node[1];
    if (fold)
      moving = [node_at, n0, n1](double t) { return lerp(node_at(n0, t), node_at(n1, t), 0.5); };
    else
      moving = [node_at, n0](double t) { return node_at(n0, t); };
    op.pursue_until_near(tg + 0.1, tr - lead_r, moving, r_anchor, "towel edge (moving)");
    op.fixate_point(tr - lead_r, r_anchor, fold ? "towel near edge" : "towel side (rotated)");
    op.set_gaze_free(tr + rng.uniform(0.15, 0.3));
  }
  op.go_rest(kRightArm);
  op.go_rest(kLeftArm);
  plan.params["towel_size_m"] = {towel->w, towel->h};
  op.set_scene({});
  plan.scene.towel = towel;
  op.finish(rng.uniform(0.8, 1.5));
}

}  // namespace gp::sim::detail
