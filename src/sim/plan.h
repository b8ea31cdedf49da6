#pragma once
// Internal: the timeline a scripted operator follows in one episode (arm motions, object
// carries, gaze fixations, events). Built by plan_task() (tasks.cpp), consumed by the
// episode generator (episode.cpp). Not part of the public API.

#include <array>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "sim/episode.h"
#include "sim/rng.h"
#include "sim/robot.h"
#include "sim/scene.h"
#include "sim/world.h"

namespace gp::sim {

// Minimum-jerk easing of a linear time fraction in [0, 1].
double min_jerk(double tau);

// Piecewise tip trajectory of one arm (the operator's commanded gripper pose over time).
class ArmTrack {
 public:
  struct Sample {
    Vec3 tip;
    double yaw = 0.0;
    double gripper = 1.0;
  };
  ArmTrack() = default;
  ArmTrack(Vec3 rest, double yaw);

  double free_time() const { return free_t_; }
  Vec3 end_position() const { return pos_; }
  double end_yaw() const { return yaw_; }
  double end_gripper() const { return grip_; }

  void hold_until(double t);
  // Straight min-jerk move (optional vertical `hump` in metres at mid-way) from the end pose.
  void move(Vec3 to, double duration, double hump = 0.0);
  void move(Vec3 to, double duration, double hump, double yaw_to);
  // Follows path(s) for s in [0, 1] over `duration` (s is the linear time fraction).
  void follow(std::function<Vec3(double)> path, double duration, double yaw_to);
  // Gripper change; returns the time the opening crosses half way (the grasp/release time).
  double grip(double to, double duration);

  Sample at(double t) const;

 private:
  struct Segment {
    double t0 = 0.0, t1 = 0.0;
    Vec3 p0, p1;
    double hump = 0.0;
    double yaw0 = 0.0, yaw1 = 0.0;
    double g0 = 1.0, g1 = 1.0;
    std::function<Vec3(double)> path;
  };
  std::vector<Segment> segs_;
  Vec3 pos_;
  double yaw_ = 0.0, grip_ = 1.0, free_t_ = 0.0;
};

using Arms = std::array<ArmTrack, 2>;

// Where the eyes should be from `t_arrive` on (world point, may move), until the next fixation.
struct Fixation {
  double t_arrive = 0.0;
  std::function<Vec3(double)> target;
  std::string label;
};

struct PlanEvent {
  std::string type;  // "grasp", "release"
  int arm = kRightArm;
  double t = 0.0;
  Vec3 anchor;               // world point the gaze dwells on before the event
  double planted_lead = -1;  // seconds; < 0 when no lead was planted
  std::string target;
};

struct TaskPlan {
  std::string instruction;
  double duration = 0.0;  // seconds
  std::shared_ptr<Arms> arms = std::make_shared<Arms>();
  std::vector<PlanEvent> events;
  std::vector<Fixation> fixations;
  SceneSpec scene;  // what the world lays out (objects, fixtures, towel, ball)
  std::vector<std::pair<std::string, Vec3>> placements;  // initial object positions
  // Called with the detected movement-onset time (t6 plants its gaze lead on it).
  std::function<void(TaskPlan&, double onset_t, Rng&)> on_onset;
  nlohmann::json params = nlohmann::json::object();
  // t6: the ball's centre over time (written per frame as truth "ball_px").
  std::function<Vec3(double)> ball;
  // Onset-anchored lead (t6): the gaze target and planted lead, filled by on_onset.
  double onset_planted_lead = -1.0;
  Vec3 onset_anchor;
};

// `instruction`: empty = the one the seed draws; otherwise one of task_instructions(task) (throws
// gp::UserError if not). The layout does not depend on it.
TaskPlan plan_task(TaskId task, Rng& rng, const SimOptions& options, const std::string& instruction = "");

}  // namespace gp::sim
