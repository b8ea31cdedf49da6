#include "sim/world.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "sim/plan.h"
#include "sim/robot.h"

namespace gp::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;
const Rgb kFloorColour{88, 86, 92};
constexpr double kCloseBelow = 0.5;  // gripper opening that counts as closing on something
constexpr double kOpenAbove = 0.6;   // ... and as letting go (hysteresis)
constexpr double kJointNoise = 0.0002;
constexpr double kTowelReach = 0.05;        // m, fingertip to the stage's edge node
constexpr double kTowelComplete = 0.8;      // stage progress that stays done on release
constexpr double kBallBlock = 0.035;        // m, open fingertips to ball centre that stop it
constexpr double kSpindleTolerance = 0.02;  // m, roll centre to post for threading
constexpr double kHandoverReach = 0.045;    // m, fingertips to an object the other gripper holds

double dist_xy(Vec3 a, Vec3 b) { return std::hypot(a.x - b.x, a.y - b.y); }

double wrap_pi(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}

Vec3 rotate_z(Vec3 v, double a) {
  const double c = std::cos(a), s = std::sin(a);
  return {c * v.x - s * v.y, s * v.x + c * v.y, v.z};
}

// Horizontal reach of a gripper for an object: its grasp point within this of the fingertips.
double reach_xy(const ObjectShape& o) {
  if (o.kind == "ball") return 0.045;
  return std::max(0.025, 0.5 * o.size + 0.01);
}

bool stacks_on(const ObjectShape& top, const ObjectShape& below) {
  return (top.kind == "bowl" && below.kind == "bowl") || (top.kind == "cube" && below.kind == "cube");
}

std::string instructed_colour(const std::string& instruction) {
  return instruction.find("red") != std::string::npos ? "red" : "yellow";
}

bool starts_with(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

}  // namespace

Perturbations parse_perturbations(const std::string& text) {
  Perturbations p;
  if (text.empty() || text == "none") return p;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item == "table") {
      p.table_colour = true;
    } else if (starts_with(item, "distractors")) {
      p.distractors = 3;
      if (item.size() > 11) {
        if (item[11] != '=') throw UserError("--perturb: bad entry '" + item + "' (distractors[=N], table)");
        try {
          p.distractors = std::stoi(item.substr(12));
        } catch (const std::exception&) {
          throw UserError("--perturb: bad distractor count in '" + item + "'");
        }
        if (p.distractors < 0 || p.distractors > 6)
          throw UserError("--perturb: distractor count must be in [0, 6], got " + item.substr(12));
      }
    } else {
      throw UserError("--perturb: unknown perturbation '" + item +
                      "' (expected none, distractors[=N], table)");
    }
  }
  return p;
}

double World::time_limit_s(TaskId task) {
  // About twice the mean demonstration length of each task (docs/sim.md#time-limits).
  switch (task) {
    case TaskId::kT1:
      return 24.0;
    case TaskId::kT2:
      return 24.0;
    case TaskId::kT3:
      return 76.0;
    case TaskId::kT4:
      return 72.0;
    case TaskId::kT5:
      return 13.0;
    case TaskId::kT6:
      return 13.0;
  }
  return 30.0;
}

struct World::Impl {
  TaskId task = TaskId::kT1;
  std::uint64_t seed = 0;
  SimOptions opt;
  std::string instruction;
  SceneSpec scene;
  WorldState s;
  Rng noise{0};
  int limit_steps = 0;
  int settle_steps = 0;
  std::vector<WorldEvent> events;
  std::vector<Closure> closures;

  const ObjectShape& shape(int i) const { return scene.shapes[i]; }

  int fixture_index(const std::string& name) const {
    for (std::size_t k = 0; k < scene.fixtures.size(); ++k)
      if (scene.fixtures[k].name == name) return static_cast<int>(k);
    return -1;
  }
  int object_index(const std::string& name) const {
    for (std::size_t k = 0; k < scene.shapes.size(); ++k)
      if (scene.shapes[k].name == name) return static_cast<int>(k);
    return -1;
  }

  void lay_out(const Perturbations& perturb) {
    s = WorldState{};
    for (std::size_t i = 0; i < scene.shapes.size(); ++i) {
      ObjectState o;
      o.base = scene.start_base[i];
      o.yaw = scene.start_yaw[i];
      s.objects.push_back(o);
    }
    if (scene.towel) s.towel_progress.assign(scene.towel->stages.size(), 0.0);
    for (int arm = 0; arm < 2; ++arm) {
      joints_to_state(inverse_kinematics(arm_geometry(arm), rest_tip(arm), 0.0, 1.0), arm, s.q);
    }
    if (perturb.any()) perturb_scene(perturb);
  }

  void perturb_scene(const Perturbations& p) {
    Rng rng(derive_seed(seed, "perturb"));
    if (p.table_colour) {
      static const Rgb kTables[4] = {{150, 120, 95}, {120, 140, 125}, {200, 200, 205}, {135, 135, 150}};
      scene.table = kTables[rng.index(4)];
    }
    static const Rgb kDistractor[3] = {{95, 95, 100}, {150, 90, 150}, {90, 160, 200}};
    for (int k = 0; k < p.distractors; ++k) {
      for (int attempt = 0; attempt < 2000; ++attempt) {
        const Vec3 c{rng.uniform(-0.38, 0.38), rng.uniform(-0.05, 0.48), 0.0};
        bool free = true;
        for (const ObjectState& o : s.objects) free = free && dist_xy(o.base, c) > 0.13;
        for (const Fixture& f : scene.fixtures)
          if (f.kind != "ramp") free = free && dist_xy(f.centre, c) > 0.18;
        if (scene.towel) free = free && std::abs(c.x - scene.towel->c0.x) > 0.30;
        if (scene.ball >= 0) free = free && c.y < 0.30;  // keep the ball's lane clear
        if (!free) continue;
        ObjectShape sh;
        sh.name = "distractor_" + std::to_string(k + 1);
        sh.kind = rng.chance(0.5) ? "cube" : "cup";
        sh.colour = kDistractor[rng.index(3)];
        sh.size = sh.kind == "cube" ? 0.025 : 0.03;
        sh.height = sh.kind == "cube" ? 0.05 : 0.07;
        scene.shapes.push_back(sh);
        scene.start_base.push_back(c);
        scene.start_yaw.push_back(rng.uniform(-kPi, kPi));
        ObjectState o;
        o.base = c;
        o.yaw = scene.start_yaw.back();
        o.distractor = true;
        s.objects.push_back(o);
        break;
      }
    }
  }

  ArmPose pose(int arm) const { return forward_kinematics(arm_geometry(arm), joints_from_state(s.q, arm)); }

  int held_object(int arm) const {
    for (std::size_t i = 0; i < s.objects.size(); ++i)
      if (s.objects[i].held_by == arm) return static_cast<int>(i);
    return -1;
  }

  Vec3 ball_base() const {
    const Vec3 start = scene.start_base[scene.ball];
    return start + s.ball_rolled * scene.ball_dir;
  }

  void try_grasp(int arm, const ArmPose& p) {
    Closure c;
    c.arm = arm;
    c.step = s.step;
    if (scene.towel && s.towel_stage < static_cast<int>(scene.towel->stages.size())) {
      const TowelStage& st = scene.towel->stages[s.towel_stage];
      const Vec3 node = scene.towel->point(st.node[arm][0], st.node[arm][1], s.towel_progress);
      c.nearest = "towel";
      c.dxy = dist_xy(p.tip, node);
      c.dz = p.tip.z - node.z;
      if (c.dxy < kTowelReach && c.dz < 0.06) {
        s.towel_held[arm] = true;
        events.push_back({"grasp", arm, s.step});
        c.took = "towel";
        closures.push_back(c);
        return;
      }
    }
    int best = -1;
    double best_z = -1e9;
    for (std::size_t i = 0; i < s.objects.size(); ++i) {
      const ObjectState& o = s.objects[i];
      if (o.held_by == arm || o.lost) continue;  // held by the other arm: a handover
      const ObjectShape& sh = shape(static_cast<int>(i));
      const Vec3 grasp = o.base + Vec3{0, 0, 0.6 * sh.height};
      const double d = dist_xy(grasp, p.tip);
      if (c.nearest.empty() || d < c.dxy) {
        c.nearest = sh.name;
        c.dxy = d;
        c.dz = p.tip.z - grasp.z;
      }
      const double reach = o.held_by >= 0 ? kHandoverReach : reach_xy(sh);
      if (d > reach || std::abs(grasp.z - p.tip.z) > 0.04) continue;
      if (o.base.z > best_z) {
        best_z = o.base.z;
        best = static_cast<int>(i);
      }
    }
    if (best >= 0) c.took = shape(best).name;
    closures.push_back(c);
    if (best < 0) return;
    events.push_back({"grasp", arm, s.step});
    ObjectState& o = s.objects[best];
    o.held_by = arm;
    o.hold_offset = {0.0, 0.0, o.base.z - p.tip.z};  // closing fingers centre the object between them
    o.hold_yaw = o.yaw - p.yaw;
    o.on = -1;
    o.in_fixture = -1;
    o.moved = true;
    for (ObjectState& other : s.objects)
      if (other.on == best) other.on = -1;  // what rested on it now rests on nothing we track
  }

  void release(int arm) {
    events.push_back({"release", arm, s.step});
    if (s.towel_held[arm]) {
      if (s.towel_held[0] && s.towel_held[1] && s.towel_stage < static_cast<int>(s.towel_progress.size())) {
        double& e = s.towel_progress[s.towel_stage];
        if (e >= kTowelComplete) {
          e = 1.0;
          ++s.towel_stage;
        } else {
          e = 0.0;
        }
      }
      s.towel_held = {false, false};
    }
    const int i = held_object(arm);
    if (i < 0) return;
    land(i);
  }

  void land(int i) {
    ObjectState& o = s.objects[i];
    const ObjectShape& sh = shape(i);
    o.held_by = -1;
    for (std::size_t k = 0; k < scene.fixtures.size(); ++k) {
      const Fixture& f = scene.fixtures[k];
      if (f.kind == "tray" && std::abs(o.base.x - f.centre.x) <= f.hx - 0.014 &&
          std::abs(o.base.y - f.centre.y) <= f.hy - 0.014) {
        o.base.z = 0.004;
        o.in_fixture = static_cast<int>(k);
        return;
      }
      if (f.kind == "spindle" && sh.kind == "roll" && dist_xy(o.base, f.centre) <= kSpindleTolerance) {
        o.base = {f.centre.x, f.centre.y, 0.012};
        o.in_fixture = static_cast<int>(k);
        return;
      }
    }
    int support = -1;
    double top = -1.0;
    for (std::size_t j = 0; j < s.objects.size(); ++j) {
      if (static_cast<int>(j) == i) continue;
      const ObjectState& b = s.objects[j];
      const ObjectShape& bs = shape(static_cast<int>(j));
      if (b.held_by >= 0 || b.lost || !stacks_on(sh, bs)) continue;
      if (dist_xy(o.base, b.base) > 0.5 * bs.size) continue;
      if (b.base.z > top) {
        top = b.base.z;
        support = static_cast<int>(j);
      }
    }
    if (support >= 0) {
      const ObjectState& b = s.objects[support];
      o.base.z = b.base.z + (sh.kind == "bowl" ? 0.022 : shape(support).height);
      o.on = support;
      return;
    }
    o.base.z = 0.0;
  }

  void update_towel(const std::array<ArmPose, 2>& poses) {
    if (!scene.towel || !s.towel_held[0] || !s.towel_held[1]) return;
    if (s.towel_stage >= static_cast<int>(scene.towel->stages.size())) return;
    const TowelStage& st = scene.towel->stages[s.towel_stage];
    double e = 0.0;
    for (int arm = 0; arm < 2; ++arm) {
      const Vec3 tip = poses[arm].tip - Vec3{0, 0, 0.012};
      if (st.fold) {
        e += std::atan2(std::max(0.0, tip.z), tip.y - st.fold_y) / kPi;
      } else {
        const double a0 = std::atan2(st.grasp[arm].y - st.centre.y, st.grasp[arm].x - st.centre.x);
        const double a1 = std::atan2(tip.y - st.centre.y, tip.x - st.centre.x);
        e += wrap_pi(a1 - a0) / st.angle;
      }
    }
    s.towel_progress[s.towel_stage] = std::clamp(0.5 * e, 0.0, 1.0);
  }

  void update_ball(double t0, double t1, const std::array<ArmPose, 2>& poses) {
    if (scene.ball < 0) return;
    ObjectState& b = s.objects[scene.ball];
    if (b.held_by >= 0 || b.moved || b.lost) return;
    const double dt = std::max(0.0, t1 - scene.ball_release_s) - std::max(0.0, t0 - scene.ball_release_s);
    if (dt <= 0.0) return;
    const ObjectShape& sh = shape(scene.ball);
    for (int arm = 0; arm < 2; ++arm) {
      const ArmPose& p = poses[arm];
      if (p.gripper > kCloseBelow && p.tip.z < sh.height + 0.04 && dist_xy(p.tip, b.base) < kBallBlock)
        return;
    }
    s.ball_rolled += scene.ball_speed * dt;
    b.base = ball_base();
    if (b.base.y < -0.32 || b.base.y > 0.65 || std::abs(b.base.x) > 0.47) b.lost = true;
  }

  void step(const State14& action) {
    const State14 prev = s.q;
    for (int k = 0; k < kStateDim; ++k) {
      const bool gripper = k % 7 == 6;
      const double err = (k % 7 == 5) ? wrap_pi(action[k] - s.q[k]) : action[k] - s.q[k];
      s.q[k] += kFollow * err;
      if (!gripper) s.q[k] += noise.normal(0.0, kJointNoise);
    }
    const double t0 = s.step / static_cast<double>(opt.fps);
    ++s.step;
    const double t1 = s.step / static_cast<double>(opt.fps);
    const std::array<ArmPose, 2> poses = {pose(0), pose(1)};
    for (int arm = 0; arm < 2; ++arm) {
      const double g0 = prev[arm * 7 + 6], g1 = s.q[arm * 7 + 6];
      const bool holding = held_object(arm) >= 0 || s.towel_held[arm];
      if (holding && g0 < kOpenAbove && g1 >= kOpenAbove) release(arm);
      if (!holding && g0 >= kCloseBelow && g1 < kCloseBelow) try_grasp(arm, poses[arm]);
    }
    for (ObjectState& o : s.objects)
      if (o.held_by >= 0) {
        const ArmPose& p = poses[o.held_by];
        o.base = p.tip + rotate_z(o.hold_offset, p.yaw);
        o.yaw = p.yaw + o.hold_yaw;
      }
    update_towel(poses);
    update_ball(t0, t1, poses);
    if (success())
      s.success_since = s.success_since < 0 ? s.step : s.success_since;
    else
      s.success_since = -1;
  }

  // ---- predicates ----
  bool resting(int i) const { return i >= 0 && s.objects[i].held_by < 0 && !s.objects[i].lost; }

  bool rests_on_chain(int i, int bottom) const {
    for (int guard = 0; guard < 16 && i >= 0; ++guard) {
      if (!resting(i)) return false;
      if (s.objects[i].on == bottom) return true;
      i = s.objects[i].on;
    }
    return false;
  }

  bool untouched(int i) const {
    const ObjectState& o = s.objects[i];
    return !o.moved && dist_xy(o.base, scene.start_base[i]) < 1e-9;
  }

  bool in_fixture(int i, const std::string& fixture) const {
    return resting(i) && s.objects[i].in_fixture >= 0 && s.objects[i].in_fixture == fixture_index(fixture);
  }

  // Stages reached and the task's stage count.
  std::pair<int, int> stages() const {
    switch (task) {
      case TaskId::kT1: {
        const std::string c = instructed_colour(instruction);
        const int near = object_index(c + "_bowl_near");
        int n = 0;
        for (int k = 1; k <= 2; ++k)
          if (rests_on_chain(object_index(c + "_bowl_far_" + std::to_string(k)), near)) ++n;
        return {n, 2};
      }
      case TaskId::kT2: {
        const int y = object_index("yellow_cube"), p = object_index("purple_cube");
        const Fixture& ring = scene.fixtures[fixture_index("ring")];
        const bool y_ok = resting(y) && s.objects[y].on < 0 && s.objects[y].base.z < 1e-6 &&
                          dist_xy(s.objects[y].base, ring.centre) <= ring.radius - 0.02;
        const bool p_ok = y_ok && resting(p) && s.objects[p].on == y;
        return {y_ok + p_ok, 2};
      }
      case TaskId::kT3: {
        int n = 0, total = 0;
        for (std::size_t i = 0; i < scene.shapes.size(); ++i) {
          if (s.objects[i].distractor) continue;
          ++total;
          const bool trash = scene.shapes[i].kind == "trash";
          if (in_fixture(static_cast<int>(i), trash ? "trash_bin" : "bussing_bin")) ++n;
        }
        return {n, total};
      }
      case TaskId::kT4:
        return {s.towel_stage, static_cast<int>(scene.towel->stages.size())};
      case TaskId::kT5: {
        const int r = object_index("roll");
        const bool on = in_fixture(r, "spindle");
        return {on ? 2 : (s.objects[r].moved ? 1 : 0), 2};
      }
      case TaskId::kT6: {
        const int b = object_index("ball");
        const bool in = in_fixture(b, "bin");
        return {in ? 2 : (s.objects[b].moved ? 1 : 0), 2};
      }
    }
    return {0, 1};
  }

  bool success() const {
    const auto [n, total] = stages();
    if (n < total) return false;
    if (task == TaskId::kT1) {
      const std::string other = instructed_colour(instruction) == "red" ? "yellow" : "red";
      for (std::size_t i = 0; i < scene.shapes.size(); ++i)
        if (starts_with(scene.shapes[i].name, other + "_bowl") && !untouched(static_cast<int>(i)))
          return false;
    }
    return true;
  }

  std::vector<Prim> prims(const WorldState& st) const {
    std::vector<Prim> out;
    out.push_back(make_polygon({{-3.0, 0.55, 0.0}, {3.0, 0.55, 0.0}, {3.0, 4.0, 0.0}, {-3.0, 4.0, 0.0}},
                               kFloorColour, -1.0));
    for (const Fixture& f : scene.fixtures) draw_fixture(f, out);
    if (scene.towel) scene.towel->draw(st.towel_progress, out);
    for (std::size_t i = 0; i < st.objects.size(); ++i)
      if (!st.objects[i].lost) draw_object(scene.shapes[i], st.objects[i].base, st.objects[i].yaw, out);
    for (int arm = 0; arm < 2; ++arm)
      draw_arm(forward_kinematics(arm_geometry(arm), joints_from_state(st.q, arm)), arm, out);
    return out;
  }

  void render(const WorldState& st, FrameImages& out) const {
    const std::vector<Prim> ps = prims(st);
    auto ensure = [](ImageRGB8& img, int w, int h) {
      if (img.width != w || img.height != h) img = ImageRGB8(w, h);
    };
    ensure(out.head, opt.head_size, opt.head_size);
    ensure(out.left_wrist, opt.wrist_width, opt.wrist_height);
    ensure(out.right_wrist, opt.wrist_width, opt.wrist_height);
    render_view(ps, HeadCamera(opt.head_size), scene.table, out.head.view());
    for (int arm = 0; arm < 2; ++arm) {
      const ArmPose p = forward_kinematics(arm_geometry(arm), joints_from_state(st.q, arm));
      ImageRGB8& img = arm == kRightArm ? out.right_wrist : out.left_wrist;
      render_view(ps, WristCamera(opt.wrist_width, opt.wrist_height, p.tip, p.yaw, arm), scene.table,
                  img.view());
      draw_wrist_fingers(p.gripper, img.view());
    }
  }
};

World::World(TaskId task, std::uint64_t seed, const SimOptions& options, const std::string& instruction,
             const Perturbations& perturb)
    : World(
          task, seed, options, instruction,
          [&] {
            Rng rng(seed);
            return plan_task(task, rng, options, instruction).scene;
          }(),
          perturb) {}

World::World(TaskId task, std::uint64_t seed, const SimOptions& options, const std::string& instruction,
             SceneSpec scene, const Perturbations& perturb)
    : impl_(std::make_unique<Impl>()) {
  GP_CHECK(options.fps > 0 && options.head_size >= 16, "invalid sim options");
  Impl& m = *impl_;
  m.task = task;
  m.seed = seed;
  m.opt = options;
  if (instruction.empty()) {
    Rng rng(seed);
    m.instruction = plan_task(task, rng, options).instruction;
  } else {
    m.instruction = instruction;
  }
  m.scene = std::move(scene);
  m.noise = Rng(derive_seed(seed, "world"));
  m.limit_steps = static_cast<int>(std::lround(time_limit_s(task) * options.fps));
  m.settle_steps = static_cast<int>(std::lround(kSettleS * options.fps));
  m.lay_out(perturb);
}

World::~World() = default;
World::World(World&&) noexcept = default;

TaskId World::task() const { return impl_->task; }
std::uint64_t World::seed() const { return impl_->seed; }
const std::string& World::instruction() const { return impl_->instruction; }
const SimOptions& World::options() const { return impl_->opt; }
const State14& World::state() const { return impl_->s.q; }
int World::steps() const { return impl_->s.step; }
double World::time_s() const { return impl_->s.step / static_cast<double>(impl_->opt.fps); }
void World::step(const State14& action) {
  State14 a;
  for (int k = 0; k < kStateDim; ++k) {
    if (!std::isfinite(action[k])) throw UserError("action: value " + std::to_string(k) + " is not finite");
    a[k] = static_cast<float>(action[k]);
  }
  impl_->step(a);
}
Observation World::observe() const {
  Observation o;
  render(o.images);
  o.state = impl_->s.q;
  o.instruction = impl_->instruction;
  return o;
}
void World::render(FrameImages& out) const { impl_->render(impl_->s, out); }
void World::render(const WorldState& s, FrameImages& out) const { impl_->render(s, out); }
std::vector<Prim> World::prims(const WorldState& s) const { return impl_->prims(s); }
bool World::success() const { return impl_->success(); }
int World::stages_reached() const { return impl_->stages().first; }
int World::stages_total() const { return impl_->stages().second; }
double World::progress() const {
  const auto [n, total] = impl_->stages();
  return total > 0 ? static_cast<double>(n) / total : 0.0;
}
bool World::done() const {
  const WorldState& s = impl_->s;
  if (s.step >= impl_->limit_steps) return true;
  return s.success_since >= 0 && s.step - s.success_since >= impl_->settle_steps;
}
int World::time_limit_steps() const { return impl_->limit_steps; }
const WorldState& World::world_state() const { return impl_->s; }
const std::vector<WorldEvent>& World::events() const { return impl_->events; }
const std::vector<Closure>& World::closures() const { return impl_->closures; }

nlohmann::json World::describe() const {
  const Impl& m = *impl_;
  nlohmann::json j;
  j["task"] = task_key(m.task);
  j["instruction"] = m.instruction;
  j["step"] = m.s.step;
  j["success"] = success();
  j["stages"] = {stages_reached(), stages_total()};
  nlohmann::json objs = nlohmann::json::array();
  for (std::size_t i = 0; i < m.s.objects.size(); ++i) {
    const ObjectState& o = m.s.objects[i];
    objs.push_back({{"name", m.scene.shapes[i].name},
                    {"base", {o.base.x, o.base.y, o.base.z}},
                    {"held_by", o.held_by},
                    {"on", o.on >= 0 ? nlohmann::json(m.scene.shapes[o.on].name) : nlohmann::json(nullptr)},
                    {"in", o.in_fixture >= 0 ? nlohmann::json(m.scene.fixtures[o.in_fixture].name)
                                             : nlohmann::json(nullptr)},
                    {"moved", o.moved},
                    {"lost", o.lost}});
  }
  j["objects"] = objs;
  if (m.scene.towel) j["towel_progress"] = m.s.towel_progress;
  return j;
}

// ---- the expert ----

struct Expert::Impl {
  TaskPlan plan;
  SimOptions opt;
  struct Tremor {
    std::array<double, 3> amp{}, freq{}, phase{};
    double at(double t) const {
      double v = 0.0;
      for (int k = 0; k < 3; ++k) v += amp[k] * std::sin(2 * kPi * freq[k] * t + phase[k]);
      return v;
    }
  };
  std::array<std::array<Tremor, 6>, 2> tremor;

  void init(TaskPlan p, Rng& rng, const SimOptions& options) {
    plan = std::move(p);
    opt = options;
    for (auto& arm : tremor)
      for (Tremor& tr : arm)
        for (int k = 0; k < 3; ++k) {
          tr.amp[k] = rng.uniform(0.0004, 0.0012);
          tr.freq[k] = rng.uniform(0.4, 2.5);
          tr.phase[k] = rng.uniform(0.0, 2 * kPi);
        }
  }

  State14 action(int step) const {
    const double t = step / static_cast<double>(opt.fps);
    State14 a{};
    for (int arm = 0; arm < 2; ++arm) {
      const ArmTrack::Sample s = (*plan.arms)[arm].at(t);
      ArmJoints j = inverse_kinematics(arm_geometry(arm), s.tip, s.yaw, s.gripper);
      for (int k = 0; k < 6; ++k) j.q[k] += tremor[arm][k].at(t);
      joints_to_state(j, arm, a);
    }
    return a;
  }
};

Expert::Expert(TaskId task, std::uint64_t seed, const SimOptions& options, const std::string& instruction)
    : impl_(std::make_unique<Impl>()) {
  Rng rng(seed);
  TaskPlan plan = plan_task(task, rng, options, instruction);
  impl_->init(std::move(plan), rng, options);
}
Expert::Expert(TaskPlan plan, Rng& rng, const SimOptions& options) : impl_(std::make_unique<Impl>()) {
  impl_->init(std::move(plan), rng, options);
}
Expert::~Expert() = default;
Expert::Expert(Expert&&) noexcept = default;
State14 Expert::action(int step) const { return impl_->action(step); }
int Expert::plan_steps() const { return static_cast<int>(std::ceil(impl_->plan.duration * impl_->opt.fps)); }
const TaskPlan& Expert::plan() const { return impl_->plan; }
const std::string& Expert::instruction() const { return impl_->plan.instruction; }

}  // namespace gp::sim
