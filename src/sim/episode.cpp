#include "sim/episode.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "core/error.h"
#include "sim/gaze.h"
#include "sim/plan.h"
#include "sim/robot.h"
#include "sim/world.h"

namespace gp::sim {

namespace {

double r3(double v) { return std::round(v * 1000.0) / 1000.0; }

nlohmann::json px_json(Vec2 p) { return nlohmann::json::array({r3(p.x), r3(p.y)}); }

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
    case TaskId::kT1:
      return {"stack red bowls", "stack yellow bowls"};
    case TaskId::kT2:
      return {"stack cubes in order: yellow first, then purple"};
    case TaskId::kT3:
      return {
          "bus the table: place dishes, bowls, and cups into the bussing bin, and place trash into the trash "
          "bin"};
    case TaskId::kT4:
      return {"fold the towel"};
    case TaskId::kT5:
      return {"insert the toilet paper roll onto the spindle"};
    case TaskId::kT6:
      return {"catch the rolling ping-pong ball and place it into the bin"};
  }
  return {};
}

std::uint64_t episode_seed(std::uint64_t suite_seed, TaskId task, int index) {
  return derive_seed(suite_seed, task_key(task), static_cast<std::uint64_t>(index));
}

int detect_movement_onset(const std::vector<std::array<double, 14>>& state, int fps, double threshold,
                          int arm) {
  const int n = static_cast<int>(state.size());
  auto speed = [&](int i) {
    double m = 0.0;
    for (int j = 0; j < 6; ++j)
      m = std::max(m, std::abs(state[i][arm * 7 + j] - state[i - 1][arm * 7 + j]) * fps);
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
  std::unique_ptr<World> world;
  std::vector<WorldState> frames;  // the world at each recorded frame
};

EpisodeGenerator::EpisodeGenerator(TaskId task, std::uint64_t seed, const SimOptions& options)
    : impl_(std::make_unique<Impl>()) {
  GP_CHECK(options.fps > 0 && options.head_size >= 16, "invalid sim options");
  impl_->opt = options;
  Rng rng(seed);
  // The recorded demonstration is the scripted operator (the expert, open loop on its plan)
  // acting in the world; the eyes then follow the same plan.
  Expert expert(plan_task(task, rng, options), rng, options);
  TaskPlan& plan = impl_->plan;
  plan = expert.plan();
  impl_->world.reset(new World(task, seed, options, plan.instruction, plan.scene, Perturbations{}));
  World& world = *impl_->world;
  EpisodeData& d = impl_->data;
  d.task = task;
  d.seed = seed;
  d.instruction = plan.instruction;
  d.fps = options.fps;
  while (!world.done()) {
    const int i = world.steps();
    impl_->frames.push_back(world.world_state());
    d.state.push_back(world.state());
    State14 a = expert.action(i);
    for (double& v : a) v = static_cast<float>(v);
    d.action.push_back(a);
    world.step(a);
  }
  d.length = static_cast<int>(d.state.size());
  d.success = world.success();
  d.progress = world.progress();
  const double dt = 1.0 / options.fps;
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
  truth["expert_success"] = d.success;
  truth["expert_progress"] = r3(d.progress);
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
  // An event happens when the world shows it (the follower's gripper crosses the threshold, a
  // frame or two after the operator's command does): each planned event takes the first unused
  // world event of its type and arm from one frame before its planned time on (within 0.5 s),
  // and its planted lead grows by that delay, so the lead is from dwell onset to what the state
  // and the images show. A planned event the world did not produce keeps the planned time.
  std::vector<bool> used(world.events().size(), false);
  for (const PlanEvent& e : evs) {
    if (e.t * options.fps >= d.length) continue;
    const int planned = static_cast<int>(std::lround(e.t * options.fps));
    int frame = planned;
    for (std::size_t k = 0; k < world.events().size(); ++k) {
      const WorldEvent& w = world.events()[k];
      if (used[k] || w.type != e.type || w.arm != e.arm || w.step < planned - 1) continue;
      if (w.step <= planned + static_cast<int>(std::lround(0.5 * options.fps))) {
        used[k] = true;
        frame = w.step;
      }
      break;
    }
    const double t = frame == planned ? e.t : static_cast<double>(frame) / options.fps;
    nlohmann::json j;
    j["type"] = e.type;
    j["arm"] = e.arm == kRightArm ? "right" : "left";
    j["time_s"] = r3(t);
    j["frame"] = frame;
    j["target"] = e.target;
    j["anchor_px"] = px_json(project(e.anchor));
    j["planted_lead_s"] =
        e.planted_lead >= 0 ? nlohmann::json(r3(e.planted_lead + (t - e.t))) : nlohmann::json(nullptr);
    events.push_back(j);
  }
  truth["events"] = events;
  nlohmann::json placements = nlohmann::json::object();
  for (const auto& [name, p] : plan.placements) placements[name] = px_json(project(p));
  truth["placements_px"] = placements;
  nlohmann::json fix = nlohmann::json::array();
  std::vector<Fixation> fs = plan.fixations;
  std::stable_sort(fs.begin(), fs.end(),
                   [](const Fixation& a, const Fixation& b) { return a.t_arrive < b.t_arrive; });
  for (const Fixation& f : fs) fix.push_back({{"t_arrive_s", r3(f.t_arrive)}, {"label", f.label}});
  truth["fixations"] = fix;
  nlohmann::json raw = nlohmann::json::array();
  for (int i = 0; i < d.length; ++i)
    raw.push_back(d.gaze_valid[i] ? px_json(d.gaze_raw[i]) : nlohmann::json(nullptr));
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
  GP_CHECK(frame >= 0 && frame < impl_->data.length, "frame out of range");
  return impl_->world->prims(impl_->frames[frame]);
}

void EpisodeGenerator::render(int frame, FrameImages& out) const {
  GP_CHECK(frame >= 0 && frame < impl_->data.length, "frame out of range");
  impl_->world->render(impl_->frames[frame], out);
}

EpisodeData generate_episode(TaskId task, std::uint64_t seed, const SimOptions& options,
                             const FrameCallback& on_frame) {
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
