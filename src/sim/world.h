#pragma once
// The six tasks as an interactive, reward-free environment (docs/sim.md#the-world).
//
// reset: World(task, seed[, instruction]) lays out the same scene the scripted operator's episode
// of that seed sees (the layout comes from the task planners, tasks.cpp). step(action) advances
// one frame (1 / fps seconds):
//   robot   the 14-D state follows the commanded joints (robot.h layout and units) as a first-order
//           lag: q += kFollow * (command - q) per frame, plus a little joint noise;
//   grasp   a gripper whose opening falls below 0.5 takes the topmost free object whose grasp point
//           (0.6 of its height above its base) is within reach of its fingertips (docs/sim.md has
//           the radii); closing on nothing holds nothing. A held object moves with the fingertips;
//   release a gripper whose opening rises above 0.6 lets go: the object lands on what is below it
//           (a bowl nests in a bowl, a cube sits on a cube, a roll threads onto the spindle post,
//           anything over a bin drops into it), otherwise on the table;
//   ball    (t6) rolls at constant speed from its release time; an open gripper low on the table
//           stops it, a missed ball rolls on off the table;
//   towel   (t4) both grippers must hold the stage's edge nodes; the stage's progress follows the
//           fingertips, and on release a stage past 80 % completes, otherwise the cloth falls back.
// Success predicates (success(), progress()) and time limits per task are in docs/sim.md.
// The episode is done() once success has held for `settle_s`, or at the task's time limit.
//
// Everything is a pure function of (task, seed, instruction, perturbations, actions): the same
// inputs give the same states and images. Thread-safety: a World is not thread-safe; distinct
// Worlds are independent.

#include <array>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sim/episode.h"
#include "sim/objects.h"
#include "sim/rng.h"

namespace gp::sim {

struct TaskPlan;
using State14 = std::array<double, 14>;

// Perturbations at reset (paper `app:robustness`), off by default. Drawn from the episode seed.
struct Perturbations {
  int distractors = 0;        // extra objects in free spots of the table
  bool table_colour = false;  // a different table colour
  bool any() const { return distractors > 0 || table_colour; }
};

// Parses "none" or a comma list of "distractors[=N]" (default 3) and "table"; throws gp::UserError.
Perturbations parse_perturbations(const std::string& text);

// What a task's scene consists of; filled by the planners (tasks.cpp).
struct SceneSpec {
  std::vector<ObjectShape> shapes;
  std::vector<Vec3> start_base;  // per object
  std::vector<double> start_yaw;
  std::vector<Fixture> fixtures;
  std::shared_ptr<const Towel> towel;  // t4
  int ball = -1;                       // t6: index of the rolling ball
  Vec3 ball_dir;
  double ball_speed = 0.0;      // m/s
  double ball_release_s = 0.0;  // when it starts rolling
  Rgb table{176, 178, 170};
};

struct ObjectState {
  Vec3 base;
  double yaw = 0.0;
  int held_by = -1;       // arm, or -1
  Vec3 hold_offset;       // base - fingertip at the grasp, in the gripper's yaw frame
  double hold_yaw = 0.0;  // object yaw - gripper yaw at the grasp
  int on = -1;            // object it rests on, or -1
  int in_fixture = -1;    // bin/spindle it rests in, or -1
  bool moved = false;     // ever grasped
  bool lost = false;      // rolled off the table
  bool distractor = false;
};

// A grasp or release that happened in the world: at frame `step` the state first shows it.
struct WorldEvent {
  std::string type;  // "grasp" | "release"
  int arm = 0;
  int step = 0;
};

// A gripper closing (its opening falling below the grasp threshold while it holds nothing),
// whether or not it took anything: what a failed grasp missed, and by how much.
struct Closure {
  int arm = 0;
  int step = 0;         // the frame at which the state first shows the closed gripper
  std::string took;     // the object taken, "towel" (t4's edge node), or "" (closed on nothing)
  std::string nearest;  // the candidate nearest the fingertips horizontally: a free object (or one
                        // the other arm holds), or t4's current edge node ("towel"); "" if none
  double dxy = 0.0;     // m, horizontal distance from the fingertips to its grasp point
  double dz = 0.0;      // m, fingertips' height minus the grasp point's (positive: above it)
};

// The dynamic part of a world at one step (what a recorded frame needs to be re-rendered).
struct WorldState {
  int step = 0;
  State14 q{};  // robot state
  std::vector<ObjectState> objects;
  std::vector<double> towel_progress;  // per stage
  int towel_stage = 0;                 // stages completed
  std::array<bool, 2> towel_held{false, false};
  double ball_rolled = 0.0;  // metres the ball rolled so far
  int success_since = -1;    // step since which success() has held, or -1
};

struct Observation {
  FrameImages images;
  State14 state{};
  std::string instruction;
};

class World {
 public:
  static constexpr double kFollow = 0.8;  // fraction of the command error closed per frame
  static constexpr double kSettleS = 2.0;

  // reset(task, seed[, instruction]): `instruction` empty = the seed's own (t1 draws its colour);
  // otherwise one of task_instructions(task), else gp::UserError.
  World(TaskId task, std::uint64_t seed, const SimOptions& options = {}, const std::string& instruction = "",
        const Perturbations& perturb = {});
  ~World();
  World(World&&) noexcept;

  TaskId task() const;
  std::uint64_t seed() const;
  const std::string& instruction() const;
  const SimOptions& options() const;

  const State14& state() const;
  int steps() const;  // frames stepped since reset
  double time_s() const;
  // Actions are taken at float32 precision (what a dataset row or an openpi reply holds), so an
  // in-process and a served policy that agree in float32 give the same episode. Throws
  // gp::UserError for a non-finite value.
  void step(const State14& action);
  Observation observe() const;
  void render(FrameImages& out) const;

  bool success() const;
  double progress() const;  // stages reached / stages, in [0, 1]
  int stages_reached() const;
  int stages_total() const;
  bool done() const;
  int time_limit_steps() const;
  // Objects, fixtures and predicate inputs as JSON (for logs and tests).
  nlohmann::json describe() const;

  const WorldState& world_state() const;
  // Every grasp and release so far (closing on nothing is no event), in order.
  const std::vector<WorldEvent>& events() const;
  // Every closure so far, in order (one per closing gripper, including those on nothing).
  const std::vector<Closure>& closures() const;
  // Table, objects and arms of a recorded state of this world (for rendering with any camera).
  std::vector<Prim> prims(const WorldState& s) const;
  void render(const WorldState& s, FrameImages& out) const;

  // The task's time limit in seconds (about twice its mean demonstration length).
  static double time_limit_s(TaskId task);

 private:
  friend class EpisodeGenerator;
  World(TaskId task, std::uint64_t seed, const SimOptions& options, const std::string& instruction,
        SceneSpec scene, const Perturbations& perturb);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The scripted operator as a policy: its commanded joints at every step of an episode, planned
// from (task, seed, instruction) alone (open loop, as the recorded demonstrations are).
class Expert {
 public:
  Expert(TaskId task, std::uint64_t seed, const SimOptions& options = {},
         const std::string& instruction = "");
  ~Expert();
  Expert(Expert&&) noexcept;
  State14 action(int step) const;  // holds the final pose after the plan ends
  int plan_steps() const;
  const std::string& instruction() const;

 private:
  friend class EpisodeGenerator;
  Expert(TaskPlan plan, Rng& rng, const SimOptions& options);  // draws the hand tremor from rng
  const TaskPlan& plan() const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gp::sim
