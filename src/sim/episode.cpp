#include "sim/episode.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "core/error.h"
#include "sim/gaze.h"
#include "sim/plan.h"
#include "sim/robot.h"

namespace gp::sim {

namespace {

constexpr double kStateLag = 0.04;  // follower arm lags the operator's command (s)
const Rgb kTableColour{176, 178, 170};
const Rgb kFloorColour{88, 86, 92};

double r3(double v) { return std::round(v * 1000.0) / 1000.0; }

nlohmann::json px_json(Vec2 p) { return nlohmann::json::array({r3(p.x), r3(p.y)}); }

struct Tremor {
  std::array<double, 3> amp{}, freq{}, phase{};
  double at(double t) const {
    double v = 0.0;
    for (int k = 0; k < 3; ++k) v += amp[k] * std::sin(6.283185307179586 * freq[k] * t + phase[k]);
    return v;
  }
};

}  // namespace

std::vector<TaskId> all_tasks() {
  return {TaskId::kT1, TaskId::kT2, TaskId::kT3, TaskId::kT4, TaskId::kT5, TaskId::kT6};
}

std::string task_key(TaskId task) {
  std::string key = "t";
  key += static_cast<char>('0' + static_cast<int>(task));
  return key;
}

TaskId parse_task(const std::string& key) {
  std::string k;
  for (char c : key) k += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (TaskId t : all_tasks())
    if (task_key(t) == k) return t;
  throw UserError("--tasks: unknown task '" + key + "' (expected t1..t6 or all)");
}

std::vector<std::string> task_instructions(TaskId task) {
  switch (task) {
    case TaskId::kT1: return {"stack red bowls", "stack yellow bowls"};
    case TaskId::kT2: return {"stack cubes in order: yellow first, then purple"};
    case TaskId::kT3:
      return {"bus the table: place dishes, bowls, and cups into the bussing bin, and place trash into the trash bin"};
    case TaskId::kT4: return {"fold the towel"};
    case TaskId::kT5: return {"insert the toilet paper roll onto the spindle"};
    case TaskId::kT6: return {"catch the rolling ping-pong ball and place it into the bin"};
  }
  return {};
}

std::uint64_t episode_seed(std::uint64_t suite_seed, TaskId task, int index) {
  return derive_seed(suite_seed, task_key(task), static_cast<std::uint64_t>(index));
}

int detect_movement_onset(const std::vector<std::array<double, 14>>& state, int fps, double threshold, int arm) {
  const int n = static_cast<int>(state.size());
  auto speed = [&](int i) {
    double m = 0.0;
    for (int j = 0; j < 6; ++j) m = std::max(m, std::abs(state[i][arm * 7 + j] - state[i - 1][arm * 7 + j]) * fps);
    return m;
  };
  for (int i = 1; i + 2 < n; ++i)
    if (speed(i) > threshold && speed(i + 1) > threshold && speed(i + 2) > threshold) return i;
  return -1;
}

struct EpisodeGenerator::Impl {
  SimOptions opt;
  TaskPlan plan;
  EpisodeData data;
};

EpisodeGenerator::EpisodeGenerator(TaskId task, std::uint64_t seed, const SimOptions& options)
    : impl_(std::make_unique<Impl>()) {
  GP_CHECK(options.fps > 0 && options.head_size >= 16, "invalid sim options");
  impl_->opt = options;
  Rng rng(seed);
  TaskPlan& plan = impl_->plan;
  plan = plan_task(task, rng, options);
  EpisodeData& d = impl_->data;
  d.task = task;
  d.seed = seed;
  d.instruction = plan.instruction;
  d.fps = options.fps;
  d.length = static_cast<int>(std::ceil(plan.duration * options.fps));
  const double dt = 1.0 / options.fps;

  std::array<std::array<Tremor, 6>, 2> tremor;
  for (auto& arm : tremor)
    for (Tremor& tr : arm)
      for (int k = 0; k < 3; ++k) {
        tr.amp[k] = rng.uniform(0.0004, 0.0012);
        tr.freq[k] = rng.uniform(0.4, 2.5);
        tr.phase[k] = rng.uniform(0.0, 6.283185307179586);
      }
  auto joints_at = [&](double t, int arm) {
    const ArmTrack::Sample s = (*plan.arms)[arm].at(t);
    ArmJoints j = inverse_kinematics(arm_geometry(arm), s.tip, s.yaw, s.gripper);
    for (int k = 0; k < 6; ++k) j.q[k] += tremor[arm][k].at(t);
    return j;
  };
  d.state.resize(d.length);
  d.action.resize(d.length);
  for (int i = 0; i < d.length; ++i) {
    const double t = i * dt;
    for (int arm = 0; arm < 2; ++arm) {
      joints_to_state(joints_at(t, arm), arm, d.action[i]);
      ArmJoints js = joints_at(t - kStateLag, arm);
      for (int k = 0; k < 6; ++k) js.q[k] += rng.normal(0.0, 0.0002);
      joints_to_state(js, arm, d.state[i]);
    }
  }
  // Movement onset: the right arm's (the paper's T6 definition), else the left arm's when the
  // right one never moves.
  int onset_arm = kRightArm;
  int onset = detect_movement_onset(d.state, options.fps, 0.5, kRightArm);
  if (onset < 0) {
    onset_arm = kLeftArm;
    onset = detect_movement_onset(d.state, options.fps, 0.5, kLeftArm);
  }
  const double onset_t = onset >= 0 ? onset * dt : -1.0;
  if (plan.on_onset && onset >= 0 && onset_arm == kRightArm) plan.on_onset(plan, onset_t, rng);

  HeadCamera head(options.head_size);
  std::vector<PixelFixation> fixations;
  for (const Fixation& f : plan.fixations) {
    auto target = f.target;
    fixations.push_back({f.t_arrive, [target, head](double t) {
                           Vec2 p;
                           head.project(target(t), p);
                           return p;
                         }});
  }
  GazeTrace trace = simulate_gaze(fixations, d.length, options.fps, options.head_size, options.gaze, rng);
  d.gaze_true = trace.eye;
  d.gaze_raw = trace.measured;
  d.gaze_valid = trace.valid;
  d.gaze = filter_gaze(trace.measured, trace.valid, options.fps, options.head_size, options.filter);

  // Ground truth.
  auto project = [&](Vec3 p) {
    Vec2 q;
    head.project(p, q);
    return q;
  };
  nlohmann::json truth;
  truth["task"] = task_key(task);
  truth["instruction"] = plan.instruction;
  truth["seed"] = seed;
  truth["fps"] = options.fps;
  truth["length"] = d.length;
  truth["head_size"] = options.head_size;
  nlohmann::json mo;
  mo["arm"] = onset_arm == kRightArm ? "right" : "left";
  mo["threshold_rad_s"] = 0.5;
  mo["frame"] = onset >= 0 ? nlohmann::json(onset) : nlohmann::json(nullptr);
  mo["time_s"] = onset >= 0 ? nlohmann::json(r3(onset_t)) : nlohmann::json(nullptr);
  if (plan.onset_planted_lead >= 0) {
    mo["planted_lead_s"] = r3(plan.onset_planted_lead);
    mo["anchor_px"] = px_json(project(plan.onset_anchor));
  } else {
    mo["planted_lead_s"] = nullptr;
    mo["anchor_px"] = nullptr;
  }
  truth["movement_onset"] = mo;
  nlohmann::json events = nlohmann::json::array();
  std::vector<PlanEvent> evs = plan.events;
  std::stable_sort(evs.begin(), evs.end(), [](const PlanEvent& a, const PlanEvent& b) { return a.t < b.t; });
  for (const PlanEvent& e : evs) {
    nlohmann::json j;
    j["type"] = e.type;
    j["arm"] = e.arm == kRightArm ? "right" : "left";
    j["time_s"] = r3(e.t);
    j["frame"] = static_cast<int>(std::lround(e.t * options.fps));
    j["target"] = e.target;
    j["anchor_px"] = px_json(project(e.anchor));
    j["planted_lead_s"] = e.planted_lead >= 0 ? nlohmann::json(r3(e.planted_lead)) : nlohmann::json(nullptr);
    events.push_back(j);
  }
  truth["events"] = events;
  nlohmann::json placements = nlohmann::json::object();
  for (const auto& [name, p] : plan.placements) placements[name] = px_json(project(p));
  truth["placements_px"] = placements;
  nlohmann::json fix = nlohmann::json::array();
  std::vector<Fixation> fs = plan.fixations;
  std::stable_sort(fs.begin(), fs.end(), [](const Fixation& a, const Fixation& b) { return a.t_arrive < b.t_arrive; });
  for (const Fixation& f : fs) fix.push_back({{"t_arrive_s", r3(f.t_arrive)}, {"label", f.label}});
  truth["fixations"] = fix;
  nlohmann::json raw = nlohmann::json::array();
  for (int i = 0; i < d.length; ++i) raw.push_back(d.gaze_valid[i] ? px_json(d.gaze_raw[i]) : nlohmann::json(nullptr));
  truth["gaze_raw"] = raw;
  nlohmann::json blinks = nlohmann::json::array();
  for (const auto& [b0, b1] : trace.blinks) blinks.push_back({r3(b0), r3(b1)});
  truth["blinks_s"] = blinks;
  truth["params"] = plan.params;
  if (plan.ball) {
    nlohmann::json ball = nlohmann::json::array();
    for (int i = 0; i < d.length; ++i) ball.push_back(px_json(project(plan.ball(i * dt))));
    truth["ball_px"] = ball;
  }
  d.truth = std::move(truth);
}

EpisodeGenerator::~EpisodeGenerator() = default;
EpisodeGenerator::EpisodeGenerator(EpisodeGenerator&&) noexcept = default;

const EpisodeData& EpisodeGenerator::data() const { return impl_->data; }
const SimOptions& EpisodeGenerator::options() const { return impl_->opt; }

std::vector<Prim> EpisodeGenerator::world_at(int frame) const {
  const EpisodeData& d = impl_->data;
  GP_CHECK(frame >= 0 && frame < d.length, "frame out of range");
  std::array<ArmPose, 2> poses;
  for (int arm = 0; arm < 2; ++arm)
    poses[arm] = forward_kinematics(arm_geometry(arm), joints_from_state(d.state[frame], arm));
  std::vector<Prim> prims;
  // The table is the background; the floor shows beyond its far edge (y > 0.55 m).
  prims.push_back(make_polygon({{-3.0, 0.55, 0.0}, {3.0, 0.55, 0.0}, {3.0, 4.0, 0.0}, {-3.0, 4.0, 0.0}}, kFloorColour, -1.0));
  impl_->plan.draw(static_cast<double>(frame) / d.fps, poses, prims);
  for (int arm = 0; arm < 2; ++arm) draw_arm(poses[arm], arm, prims);
  return prims;
}

void EpisodeGenerator::render(int frame, FrameImages& out) const {
  const SimOptions& o = impl_->opt;
  const EpisodeData& d = impl_->data;
  const std::vector<Prim> prims = world_at(frame);
  auto ensure = [](ImageRGB8& img, int w, int h) {
    if (img.width != w || img.height != h) img = ImageRGB8(w, h);
  };
  ensure(out.head, o.head_size, o.head_size);
  ensure(out.left_wrist, o.wrist_width, o.wrist_height);
  ensure(out.right_wrist, o.wrist_width, o.wrist_height);
  render_view(prims, HeadCamera(o.head_size), kTableColour, out.head.view());
  for (int arm = 0; arm < 2; ++arm) {
    const ArmPose pose = forward_kinematics(arm_geometry(arm), joints_from_state(d.state[frame], arm));
    ImageRGB8& img = arm == kRightArm ? out.right_wrist : out.left_wrist;
    render_view(prims, WristCamera(o.wrist_width, o.wrist_height, pose.tip, pose.yaw, arm), kTableColour, img.view());
    draw_wrist_fingers(pose.gripper, img.view());
  }
}

EpisodeData generate_episode(TaskId task, std::uint64_t seed, const SimOptions& options, const FrameCallback& on_frame) {
  EpisodeGenerator gen(task, seed, options);
  if (on_frame) {
    FrameImages images;
    for (int i = 0; i < gen.data().length; ++i) {
      gen.render(i, images);
      on_frame(i, images);
    }
  }
  return gen.data();
}

}  // namespace gp::sim
