#pragma once
// Internal to gp_sim: the shared machinery of the six task planners (sim/task_t*.cpp): the
// scene's colours, carried bodies, and the Operator that moves the arms and the eyes. The
// eyes arrive on the next target a planted lead before the hand acts on it (grasp) or at it
// (release), pursue carried objects in between, and rest on the last target at the end. Not a
// public API; plan_task (plan.h) is.

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "sim/plan.h"

namespace gp::sim::detail {

constexpr double kPi = 3.14159265358979323846;

// Colours (RGB). The t6 ball is the core colour-blob detector's orange.
const Rgb kRed{205, 40, 40};
const Rgb kYellow{235, 200, 35};
const Rgb kPurple{125, 55, 175};
const Rgb kOrange{255, 120, 0};
const Rgb kRingRed{200, 30, 70};
const Rgb kWhite{238, 238, 232};

inline double sample_lead(Rng& rng, const LeadDistribution& d) {
  return rng.normal_clipped(d.mean_s, d.sd_s, d.min_s, d.max_s);
}

inline double dist_xy(Vec3 a, Vec3 b) { return std::hypot(a.x - b.x, a.y - b.y); }

// A rigid object that may be carried by an arm.
struct Carry {
  double t0 = 0.0, t1 = 0.0;  // grasp, release
  int arm = 0;
  Vec3 rest_after;  // base position after the release
};

struct Body {
  std::string name;
  std::string kind;  // bowl, cube, plate, cup, trash, roll, ball
  Rgb colour;
  Vec3 pos;  // base centre (bottom) before any carry
  double height = 0.05;
  double size = 0.05;  // radius or half side
  double yaw = 0.0;
  std::vector<Vec3> outline;  // trash footprint (relative, metres)
  std::vector<Carry> carries;
  std::function<Vec3(double)> free_motion;  // optional motion before the first carry (ball)

  // Base centre at time t; `tip_of(arm)` gives a gripper tip while carried.
  template <class TipFn>
  Vec3 base_at(double t, const TipFn& tip_of) const {
    Vec3 p = (free_motion && (carries.empty() || t < carries.front().t0)) ? free_motion(t) : pos;
    for (const Carry& c : carries) {
      if (t < c.t0) break;
      if (t <= c.t1) return tip_of(c.arm) - Vec3{0.0, 0.0, 0.6 * height};
      p = c.rest_after;
    }
    return p;
  }
  Vec3 top(Vec3 base) const { return base + Vec3{0.0, 0.0, height}; }
};

using Bodies = std::vector<Body>;

// Top of body i over time, carried bodies following the planned tips.
inline std::function<Vec3(double)> body_pursuit(std::shared_ptr<Bodies> bs, std::shared_ptr<Arms> arms,
                                                int i) {
  return [bs, arms, i](double t) {
    const Body& b = (*bs)[i];
    return b.top(b.base_at(t, [&](int a) { return (*arms)[a].at(t).tip; }));
  };
}

// Pursuit of `moving` from t_from, frozen once it comes within 1.6 dwell radii (R = 150 px of a
// 2160-px view, the paper's T3 radius) of `anchor`, so that the measured dwell on the anchor
// starts when the eyes jump there (t_until), not while they follow the object in.
inline void add_pursuit(std::vector<Fixation>& fixations, int head_size, double t_from, double t_until,
                        std::function<Vec3(double)> moving, Vec3 anchor, const std::string& label) {
  const double radius_px = 150.0 / 2160.0 * head_size;
  HeadCamera cam(head_size);
  Vec2 ap;
  cam.project(anchor, ap);
  double t_freeze = t_until;
  for (double t = t_from; t < t_until; t += 0.01) {
    Vec2 mp;
    cam.project(moving(t), mp);
    if (std::hypot(mp.x - ap.x, mp.y - ap.y) < 1.6 * radius_px) {
      t_freeze = t;
      break;
    }
  }
  fixations.push_back(
      {t_from, [moving, t_freeze](double t) { return moving(std::min(t, t_freeze)); }, label});
}

// Shared state of a planner: the arms, the objects, and the operator's eye schedule.
class Operator {
 public:
  // `tempo` scales every motion duration (task-specific pace, so episode lengths follow the
  // paper's `tab:dataset_stats`); the operator's own pace varies on top of it.
  Operator(TaskPlan& plan, Rng& rng, const SimOptions& opt, double tempo)
      : plan_(plan), rng_(rng), opt_(opt) {
    (*plan_.arms)[kRightArm] = ArmTrack(rest_tip(kRightArm), 0.0);
    (*plan_.arms)[kLeftArm] = ArmTrack(rest_tip(kLeftArm), 0.0);
    speed_ = rng_.uniform(0.9, 1.25) * tempo;
    gaze_free_ = rng_.uniform(0.3, 0.8);
    plan_.params["operator_slowness"] = speed_;
  }

  ArmTrack& arm(int a) { return (*plan_.arms)[a]; }
  double slow() const { return speed_; }
  double gaze_free() const { return gaze_free_; }
  void set_gaze_free(double t) { gaze_free_ = t; }
  Rng& rng() { return rng_; }
  std::shared_ptr<Bodies> bodies = std::make_shared<Bodies>();

  void fixate(double t_arrive, std::function<Vec3(double)> target, std::string label) {
    plan_.fixations.push_back({t_arrive, std::move(target), std::move(label)});
  }
  void fixate_point(double t_arrive, Vec3 p, std::string label) {
    fixate(
        t_arrive, [p](double) { return p; }, std::move(label));
  }

  // Planned (not rendered) top of body `i` at time t.
  Vec3 planned_top(int i, double t) const {
    const Body& b = (*bodies)[i];
    auto arms = plan_.arms;
    return b.top(b.base_at(t, [&](int a) { return (*arms)[a].at(t).tip; }));
  }
  std::function<Vec3(double)> pursue_body(int i) const { return body_pursuit(bodies, plan_.arms, i); }

  void pursue_until_near(double t_from, double t_until, std::function<Vec3(double)> moving, Vec3 anchor,
                         const std::string& label) {
    add_pursuit(plan_.fixations, opt_.head_size, t_from, t_until, std::move(moving), anchor, label);
  }

  struct PickPlace {
    double grasp_t = 0.0, release_t = 0.0;
    double grasp_lead = 0.0, release_lead = 0.0;
  };

  // Picks body `i` with `a`, places its base at `place_base`; the gaze dwells on the object a
  // grasp lead before closure and on `place_anchor` a release lead before opening.
  PickPlace pick_place(int a, int i, Vec3 place_base, Vec3 place_anchor, const std::string& place_label,
                       const LeadDistribution& lg, const LeadDistribution& lr, double lower_s = 0.4,
                       double grip_closed = 0.35) {
    Body& b = (*bodies)[i];
    ArmTrack& tr = arm(a);
    const Vec3 obj_base = b.base_at(tr.free_time(), [&](int k) { return arm(k).at(tr.free_time()).tip; });
    const Vec3 grasp_tip = obj_base + Vec3{0, 0, 0.6 * b.height};
    const Vec3 hover = grasp_tip + Vec3{0, 0, 0.10};
    const double t_reach = std::clamp(0.55 + 1.1 * dist_xy(tr.end_position(), hover), 0.8, 1.8) * speed_;
    const double d_desc = 0.45 * speed_, d_close = 0.3, d_lift = 0.4 * speed_, d_open = 0.25;
    const double d_lower = lower_s * speed_;
    const Vec3 place_tip = place_base + Vec3{0, 0, 0.6 * b.height};
    const Vec3 place_hover = place_tip + Vec3{0, 0, 0.10};
    double t_transport = std::clamp(0.55 + 1.1 * dist_xy(hover, place_hover), 0.8, 1.8) * speed_;
    const double yaw = rng_.normal(0.0, 0.25);

    PickPlace r;
    r.grasp_lead = sample_lead(rng_, lg);
    r.release_lead = sample_lead(rng_, lr);
    const double tg = std::max(gaze_free_ + r.grasp_lead, tr.free_time() + t_reach + d_desc + 0.5 * d_close);
    double trel = tg + 0.5 * d_close + d_lift + t_transport + d_lower + 0.5 * d_open;
    if (trel - r.release_lead < tg + 0.35) {
      t_transport += (tg + 0.35) - (trel - r.release_lead);
      trel = tg + 0.35 + r.release_lead;
    }
    const Vec3 obj_top = b.top(obj_base);
    fixate_point(tg - r.grasp_lead, obj_top, b.name);

    tr.hold_until(tg - 0.5 * d_close - d_desc - t_reach);
    tr.move(hover, t_reach, 0.0, yaw);
    tr.move(grasp_tip, d_desc);
    r.grasp_t = tr.grip(grip_closed, d_close);
    tr.move(hover, d_lift);
    tr.move(place_hover, t_transport, 0.03, rng_.normal(0.0, 0.2));
    tr.move(place_tip, d_lower);
    r.release_t = tr.grip(1.0, d_open);
    tr.move(place_hover, d_lift);
    b.carries.push_back({r.grasp_t, r.release_t, a, place_base});

    pursue_until_near(r.grasp_t + 0.1, r.release_t - r.release_lead, pursue_body(i), place_anchor,
                      b.name + " (carried)");
    fixate_point(r.release_t - r.release_lead, place_anchor, place_label);
    plan_.events.push_back({"grasp", a, r.grasp_t, obj_top, r.grasp_lead, b.name});
    plan_.events.push_back({"release", a, r.release_t, place_anchor, r.release_lead, place_label});
    gaze_free_ = r.release_t + rng_.uniform(0.1, 0.25);
    return r;
  }

  // Picks body `i` with arm `a`, hands it over to the other arm in front of the robot, which
  // places it. Gaze: the object (a grasp lead before a's closure), pursuit through the handoff,
  // the site (a release lead before the final opening). The handoff's own grasp and release
  // carry no planted lead (the eyes are already on the object there).
  void handoff_place(int a, int i, Vec3 place_base, Vec3 place_anchor, const std::string& place_label,
                     const LeadDistribution& lg, const LeadDistribution& lr) {
    const int b_arm = 1 - a;
    Body& b = (*bodies)[i];
    ArmTrack& ta = arm(a);
    ArmTrack& tb = arm(b_arm);
    const Vec3 obj_base = b.base_at(ta.free_time(), [&](int k) { return arm(k).at(ta.free_time()).tip; });
    const Vec3 grasp_tip = obj_base + Vec3{0, 0, 0.6 * b.height};
    const Vec3 hover = grasp_tip + Vec3{0, 0, 0.10};
    const Vec3 hand{0.0, 0.5 * (obj_base.y + place_base.y) - 0.05, 0.16};
    const double t_reach = std::clamp(0.55 + 1.1 * dist_xy(ta.end_position(), hover), 0.8, 1.8) * speed_;
    const double d_desc = 0.45 * speed_, d_close = 0.3, d_lift = 0.4 * speed_, d_open = 0.25;
    const double lead_g = sample_lead(rng_, lg), lead_r = sample_lead(rng_, lr);
    const double tg = std::max(gaze_free_ + lead_g, ta.free_time() + t_reach + d_desc + 0.5 * d_close);
    const Vec3 obj_top = b.top(obj_base);
    fixate_point(tg - lead_g, obj_top, b.name);
    ta.hold_until(tg - 0.5 * d_close - d_desc - t_reach);
    ta.move(hover, t_reach, 0.0, rng_.normal(0.0, 0.2));
    ta.move(grasp_tip, d_desc);
    const double tga = ta.grip(0.35, d_close);
    ta.move(hover, d_lift);
    ta.move(hand, std::clamp(0.55 + 1.1 * dist_xy(hover, hand), 0.8, 1.6) * speed_, 0.02);
    const double t_meet = ta.free_time();
    // The receiving arm comes in from its own side and closes next to the giving fingers.
    const Vec3 hand_b = hand + Vec3{b_arm == kRightArm ? 0.03 : -0.03, 0.0, 0.0};
    tb.hold_until(std::max(tb.free_time(), t_meet - 1.0 * speed_));
    tb.move(hand_b + Vec3{b_arm == kRightArm ? 0.08 : -0.08, 0, 0}, 0.8 * speed_, 0.0, 0.0);
    tb.hold_until(t_meet);
    tb.move(hand_b, 0.35 * speed_);
    const double tgb = tb.grip(0.35, d_close);
    ta.hold_until(tgb + 0.5 * d_close);
    const double tra = ta.grip(1.0, d_open);
    ta.move(hand + Vec3{a == kRightArm ? 0.10 : -0.10, -0.05, 0.02}, 0.5 * speed_);
    const Vec3 place_tip = place_base + Vec3{0, 0, 0.6 * b.height};
    const Vec3 place_hover = place_tip + Vec3{0, 0, 0.10};
    tb.hold_until(tra);
    double t_transport = std::clamp(0.55 + 1.1 * dist_xy(hand_b, place_hover), 0.8, 1.8) * speed_;
    double trb = tb.free_time() + t_transport + 0.4 * speed_ + 0.5 * d_open;
    if (trb - lead_r < tgb + 0.35) t_transport += (tgb + 0.35) - (trb - lead_r);
    tb.move(place_hover, t_transport, 0.02);
    tb.move(place_tip, 0.4 * speed_);
    trb = tb.grip(1.0, d_open);
    tb.move(place_hover, d_lift);
    b.carries.push_back({tga, tgb, a, {}});
    b.carries.push_back({tgb, trb, b_arm, place_base});
    pursue_until_near(tga + 0.1, trb - lead_r, pursue_body(i), place_anchor, b.name + " (carried)");
    fixate_point(trb - lead_r, place_anchor, place_label);
    plan_.events.push_back({"grasp", a, tga, obj_top, lead_g, b.name});
    plan_.events.push_back({"grasp", b_arm, tgb, hand, -1.0, b.name + " (handoff)"});
    plan_.events.push_back({"release", a, tra, hand, -1.0, b.name + " (handoff)"});
    plan_.events.push_back({"release", b_arm, trb, place_anchor, lead_r, place_label});
    gaze_free_ = trb + rng_.uniform(0.1, 0.25);
    go_rest(a);
    go_rest(b_arm);
  }

  void go_rest(int a, double after = 0.0) {
    ArmTrack& tr = arm(a);
    tr.hold_until(after);
    tr.move(rest_tip(a), std::clamp(0.5 + dist_xy(tr.end_position(), rest_tip(a)), 0.8, 1.6) * speed_, 0.0,
            0.0);
  }

  void finish(double tail_s) {
    double t_end = 0.0;
    for (int a = 0; a < 2; ++a) t_end = std::max(t_end, arm(a).free_time());
    plan_.duration = t_end + tail_s;
  }

  // Random placements with minimum centre distances, inside [x0, x1] x [y0, y1].
  std::vector<Vec3> scatter(int n, double x0, double x1, double y0, double y1, double min_dist,
                            const std::vector<Vec3>& avoid = {}, double avoid_dist = 0.0) {
    std::vector<Vec3> pts;
    for (int attempt = 0; attempt < 20000 && static_cast<int>(pts.size()) < n; ++attempt) {
      const Vec3 p{rng_.uniform(x0, x1), rng_.uniform(y0, y1), 0.0};
      bool ok = true;
      for (const Vec3& q : pts) ok = ok && dist_xy(p, q) >= min_dist;
      for (const Vec3& q : avoid) ok = ok && dist_xy(p, q) >= avoid_dist;
      if (ok) pts.push_back(p);
    }
    GP_CHECK(static_cast<int>(pts.size()) == n, "placement sampling failed");
    return pts;
  }

  void record_placements() {
    for (const Body& b : *bodies) plan_.placements.push_back({b.name, b.top(b.pos)});
  }

  // The world's view of the planned scene: the objects where they start, and the fixtures.
  void set_scene(std::vector<Fixture> fixtures) {
    SceneSpec& sc = plan_.scene;
    for (const Body& b : *bodies) {
      sc.shapes.push_back({b.name, b.kind, b.colour, b.height, b.size, b.outline});
      sc.start_base.push_back(b.pos);
      sc.start_yaw.push_back(b.yaw);
    }
    sc.fixtures = std::move(fixtures);
  }

  TaskPlan& plan_;
  Rng& rng_;
  const SimOptions& opt_;

 private:
  double speed_ = 1.0;
  double gaze_free_ = 0.5;
};

inline int arm_for(Vec3 p) { return p.x >= 0.0 ? kRightArm : kLeftArm; }

inline Fixture tray(const std::string& name, Vec3 c, double hx, double hy, Rgb rim, Rgb floor) {
  Fixture f = make_fixture(name, "tray", c);
  f.hx = hx;
  f.hy = hy;
  f.rim = rim;
  f.floor = floor;
  return f;
}

// One planner per task: lays out the objects of `plan`, then lets `op` act them out.
void plan_t1(TaskPlan& plan, Operator& op, int variant);  // variant: which instruction (colour order)
void plan_t2(TaskPlan& plan, Operator& op);
void plan_t3(TaskPlan& plan, Operator& op);
void plan_t4(TaskPlan& plan, Operator& op);
void plan_t5(TaskPlan& plan, Operator& op);
void plan_t6(TaskPlan& plan, Operator& op);

}  // namespace gp::sim::detail
