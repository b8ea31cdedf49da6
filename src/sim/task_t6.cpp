// Task T6's planner (sim/operator.h).
#include "sim/operator.h"

namespace gp::sim::detail {

// T6: catch the rolling ball
void plan_t6(TaskPlan& plan, Operator& op) {
  Rng& rng = op.rng();
  plan.instruction = "catch the rolling ping-pong ball and place it into the bin";
  const double r = 0.03;
  const Vec3 b0{rng.uniform(-0.22, 0.22), 0.50, 0.0};
  const Vec3 p_catch{rng.uniform(-0.02, 0.26), rng.uniform(0.06, 0.18), 0.0};
  const double v = rng.uniform(0.16, 0.24);
  const double t_roll = rng.uniform(0.5, 1.0);
  const double t_catch = t_roll + dist_xy(b0, p_catch) / v;
  const Vec3 bin{rng.uniform(0.2, 0.32), rng.uniform(-0.21, -0.15), 0.0};
  Body ball;
  ball.name = "ball";
  ball.kind = "ball";
  ball.colour = kOrange;
  ball.size = r;
  ball.height = 2 * r;
  ball.pos = b0;
  const Vec3 dir = (1.0 / dist_xy(b0, p_catch)) * (p_catch - b0);
  ball.free_motion = [b0, dir, v, t_roll](double t) { return b0 + (v * std::max(0.0, t - t_roll)) * dir; };
  op.bodies->push_back(ball);
  op.record_placements();
  plan.placements.push_back({"catch_point", p_catch + Vec3{0, 0, 2 * r}});
  plan.placements.push_back({"bin", bin});
  plan.params["ball_speed_mps"] = v;
  plan.params["ball_release_s"] = t_roll;
  plan.params["ball_arrival_s"] = t_catch;

  // Catch: a fast reach with the right arm that ends where and when the ball arrives.
  ArmTrack& arm = op.arm(kRightArm);
  const double t_reach = rng.uniform(0.72, 0.86);
  const Vec3 grasp_tip = p_catch + Vec3{0, 0, 0.6 * ball.height};
  arm.hold_until(t_catch - t_reach);
  arm.move(grasp_tip, t_reach, 0.03, rng.normal(0.0, 0.2));
  const double tg = arm.grip(0.3, 0.15);
  (*op.bodies)[0].carries.push_back({t_catch, 0.0, kRightArm, {}});
  // Drop into the bin.
  const Vec3 bin_hover = bin + Vec3{0, 0, 0.16};
  arm.move(grasp_tip + Vec3{0, 0, 0.08}, 0.35 * op.slow());
  arm.move(bin_hover, std::clamp(0.55 + 1.1 * dist_xy(grasp_tip, bin), 0.8, 1.4) * op.slow(), 0.02);
  const double lead_r = sample_lead(rng, op.opt_.leads.other_release);
  arm.hold_until(std::max(arm.free_time(), tg + 0.35 + lead_r - 0.1));
  const double tr = arm.grip(1.0, 0.2);
  (*op.bodies)[0].carries.back().t1 = tr;
  (*op.bodies)[0].carries.back().rest_after =
      bin + Vec3{rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), 0.0};
  op.go_rest(kRightArm, tr + 0.1);
  plan.events.push_back({"grasp", kRightArm, tg, p_catch + Vec3{0, 0, 2 * r}, -1.0, "ball"});
  plan.events.push_back({"release", kRightArm, tr, bin + Vec3{0, 0, 0.06}, lead_r, "bin"});

  op.fixate(0.0, op.pursue_body(0), "ball");
  {
    auto ball_top = op.pursue_body(0);
    plan.ball = [ball_top, r](double t) { return ball_top(t) - Vec3{0, 0, r}; };
  }
  auto bodies = op.bodies;
  const Vec3 anchor = p_catch + Vec3{0, 0, 2 * r};
  const LeadDistribution onset_leads = op.opt_.leads.t6_onset;
  const int head_size = op.opt_.head_size;
  plan.on_onset = [=](TaskPlan& p, double onset, Rng& rg) {
    double lead = sample_lead(rg, onset_leads);
    const double earliest = t_roll + 0.25;
    if (onset - lead < earliest) lead = onset - earliest;
    p.onset_planted_lead = lead;
    p.onset_anchor = anchor;
    p.fixations.push_back({onset - lead, [anchor](double) { return anchor; }, "interception point"});
    add_pursuit(p.fixations, head_size, t_catch + 0.1, tr - lead_r, body_pursuit(bodies, p.arms, 0),
                bin + Vec3{0, 0, 0.06}, "ball (carried)");
    p.fixations.push_back({tr - lead_r, [bin](double) { return bin + Vec3{0, 0, 0.06}; }, "bin"});
  };
  op.set_scene(
      {make_fixture("ramp", "ramp", {}), tray("bin", bin, 0.075, 0.065, {55, 55, 65}, {85, 85, 98})});
  plan.scene.ball = 0;
  plan.scene.ball_dir = dir;
  plan.scene.ball_speed = v;
  plan.scene.ball_release_s = t_roll;
  op.finish(rng.uniform(0.8, 1.3));
}

}  // namespace gp::sim::detail
