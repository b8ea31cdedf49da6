// The six scripted tasks. Each planner lays out the objects, then lets an "operator" move the
// arms and the eyes: the eyes arrive on the next target a planted lead before the hand acts
// on it (grasp) or at it (release), pursue carried objects in between, and rest on the last
// target at the end.

#include <algorithm>
#include <cmath>
#include <memory>

#include "core/error.h"
#include "sim/plan.h"

namespace gp::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Colours (RGB). The t6 ball is the core colour-blob detector's orange.
const Rgb kRed{205, 40, 40};
const Rgb kYellow{235, 200, 35};
const Rgb kPurple{125, 55, 175};
const Rgb kOrange{255, 120, 0};
const Rgb kRingRed{200, 30, 70};
const Rgb kWhite{238, 238, 232};


double sample_lead(Rng& rng, const LeadDistribution& d) {
  return rng.normal_clipped(d.mean_s, d.sd_s, d.min_s, d.max_s);
}

double dist_xy(Vec3 a, Vec3 b) { return std::hypot(a.x - b.x, a.y - b.y); }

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
std::function<Vec3(double)> body_pursuit(std::shared_ptr<Bodies> bs, std::shared_ptr<Arms> arms, int i) {
  return [bs, arms, i](double t) {
    const Body& b = (*bs)[i];
    return b.top(b.base_at(t, [&](int a) { return (*arms)[a].at(t).tip; }));
  };
}

// Pursuit of `moving` from t_from, frozen once it comes within 1.6 dwell radii (R = 150 px of a
// 2160-px view, the paper's T3 radius) of `anchor`, so that the measured dwell on the anchor
// starts when the eyes jump there (t_until), not while they follow the object in.
void add_pursuit(std::vector<Fixation>& fixations, int head_size, double t_from, double t_until,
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

int arm_for(Vec3 p) { return p.x >= 0.0 ? kRightArm : kLeftArm; }

Fixture tray(const std::string& name, Vec3 c, double hx, double hy, Rgb rim, Rgb floor) {
  Fixture f = make_fixture(name, "tray", c);
  f.hx = hx;
  f.hy = hy;
  f.rim = rim;
  f.floor = floor;
  return f;
}

// ---- T1: stack bowls -------------------------------------------------------------------------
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

// ---- T2: stack cubes in order ---------------------------------------------------------------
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

// ---- T3: bus table ----------------------------------------------------------------------------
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

// ---- T4: fold towel ---------------------------------------------------------------------------
// The towel's stage geometry is objects.cpp's Towel; the plan times each stage [t0, t1] and moves
// it with a min-jerk profile, the grippers following the held nodes.
struct StageTimes {
  std::vector<std::pair<double, double>> t;
  std::vector<double> progress_at(double time) const {
    std::vector<double> p;
    for (const auto& [t0, t1] : t) p.push_back(time <= t0 ? 0.0 : min_jerk(std::min(1.0, (time - t0) / (t1 - t0))));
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
      tr_a.follow([node_at, nd, t0, t1](double u) { return node_at(nd, t0 + u * (t1 - t0)) + Vec3{0, 0, 0.012}; },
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

// ---- T5: insert the roll onto the spindle -----------------------------------------------------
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

// ---- T6: catch the rolling ball ---------------------------------------------------------------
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
  op.set_scene({make_fixture("ramp", "ramp", {}), tray("bin", bin, 0.075, 0.065, {55, 55, 65}, {85, 85, 98})});
  plan.scene.ball = 0;
  plan.scene.ball_dir = dir;
  plan.scene.ball_speed = v;
  plan.scene.ball_release_s = t_roll;
  op.finish(rng.uniform(0.8, 1.3));
}

}  // namespace

TaskPlan plan_task(TaskId task, Rng& rng, const SimOptions& options, const std::string& instruction) {
  TaskPlan plan;
  // Planners' closures hold only shared state (bodies, arms, towel), never the Operator.
  const double tempo = task == TaskId::kT4   ? 1.45
                       : task == TaskId::kT1 ? 1.2
                       : task == TaskId::kT2 ? 1.08
                                             : 1.0;
  const std::vector<std::string> instructions = task_instructions(task);
  int variant = -1;
  for (std::size_t k = 0; k < instructions.size(); ++k)
    if (instructions[k] == instruction) variant = static_cast<int>(k);
  if (!instruction.empty() && variant < 0)
    throw UserError("instruction '" + instruction + "' is not one of task " + task_key(task) + "'s");
  auto op = std::make_unique<Operator>(plan, rng, options, tempo);
  switch (task) {
    case TaskId::kT1: {
      const int drawn = rng.index(2);  // drawn even when the instruction is given: same layout either way
      plan_t1(plan, *op, variant >= 0 ? variant : drawn);
      break;
    }
    case TaskId::kT2:
      plan_t2(plan, *op);
      break;
    case TaskId::kT3:
      plan_t3(plan, *op);
      break;
    case TaskId::kT4:
      plan_t4(plan, *op);
      break;
    case TaskId::kT5:
      plan_t5(plan, *op);
      break;
    case TaskId::kT6:
      plan_t6(plan, *op);
      break;
  }
  return plan;
}

}  // namespace gp::sim
