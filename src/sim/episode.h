#pragma once
// The synthetic GazeMani-style task suite: one episode = a scripted bimanual operator doing one
// of six tasks (paper `app:tasks`) while a human-like gaze model looks at the task-relevant
// objects ahead of the hands. Everything is a pure function of (task, seed, options).
//
// Outputs per frame (frame i at time i / fps):
//   state  [14]  rendered robot joints (robot.h layout; radians, gripper opening in [0, 1])
//   action [14]  the operator's commanded joints at the same instant (state lags it ~40 ms)
//   gaze   [2]   Kalman-filtered gaze in head-image pixels (core/image.h convention), always
//                finite (coasts through missing samples)
//   gaze_valid   whether the eye tracker produced a sample (false in blinks and dropouts)
//   gaze_raw     the unfiltered tracker sample (meaningless where !gaze_valid)
//   images       head (square, head_size) and two wrist views (wrist_width x wrist_height)
// plus ground truth (events with their planted gaze leads and anchors) as JSON, the per-episode
// entry of meta/sim_truth.json (schema in docs/sim.md).
//
// Thread-safety: an EpisodeGenerator is immutable after construction; render() may be called
// from several threads on distinct output images.

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/image.h"
#include "sim/scene.h"

namespace gp::sim {

enum class TaskId { kT1 = 1, kT2, kT3, kT4, kT5, kT6 };

std::vector<TaskId> all_tasks();
std::string task_key(TaskId task);  // "t1" .. "t6"
// Parses "t1".."t6" (case-insensitive); throws gp::UserError naming the value otherwise.
TaskId parse_task(const std::string& key);
// The paper's instructions, verbatim; t1 has two ("stack red bowls", "stack yellow bowls").
std::vector<std::string> task_instructions(TaskId task);

// Planted anticipation leads (seconds): normal(mean, sd) clipped to [min_s, max_s].
struct LeadDistribution {
  double mean_s = 1.0;
  double sd_s = 0.25;
  double min_s = 0.45;
  double max_s = 3.0;
};

struct GazeLeads {
  LeadDistribution t6_onset{0.95, 0.20, 0.45, 1.6};    // dwell onset -> right-arm movement onset
  LeadDistribution t3_grasp{1.70, 0.35, 0.8, 2.8};     // dwell on next object -> gripper closure
  LeadDistribution t3_release{0.90, 0.18, 0.6, 1.4};   // dwell on placement -> gripper opening
  LeadDistribution other_grasp{1.20, 0.30, 0.6, 2.2};  // t1, t2, t4, t5 (and t6's ball pickup)
  LeadDistribution other_release{0.85, 0.18, 0.6, 1.4};
};

// Eye and eye-tracker model. Lengths are fractions of the head image width.
struct GazeModel {
  double fixation_offset_sd = 0.006;  // constant per-fixation aiming error
  double drift_sd = 0.004;            // fixational drift (Ornstein-Uhlenbeck), stationary sd
  double drift_tau_s = 0.4;
  double tracker_noise_sd = 0.010;  // white measurement noise per sample
  double blink_rate_hz = 0.25;      // Poisson blink onsets
  double blink_min_s = 0.10, blink_max_s = 0.30;
  double dropout_prob = 0.01;     // isolated missing samples
  double saccade_base_s = 0.025;  // saccade duration = base + per_deg * amplitude
  double saccade_per_deg_s = 0.0022;
  double field_of_view_deg = 90.0;  // of the head image width (for saccade amplitudes)
};

// Kalman smoothing of the recorded trace (gp::ConstantVelocityKalman). Pixel quantities are
// fractions of the head image width, so the filter behaves the same at any --size.
struct GazeFilter {
  double measurement_sd = 0.010;  // r_x = r_y = (measurement_sd * width)^2
  double accel_sd = 2.0;          // sigma_a, widths per s^2 (smooths fixations, saccades settle in ~2 frames)
  double gate = 2.0;              // innovation gate (widths): off, saccades are real jumps
  int max_coast = 12;             // frames coasted without a sample before the track is dropped
};

struct SimOptions {
  int fps = 15;
  int head_size = 224;
  int wrist_width = 128;
  int wrist_height = 96;
  GazeLeads leads;
  GazeModel gaze;
  GazeFilter filter;
};

struct EpisodeData {
  TaskId task = TaskId::kT1;
  std::uint64_t seed = 0;
  std::string instruction;
  int fps = 15;
  int length = 0;  // frames
  std::vector<std::array<double, 14>> state, action;
  std::vector<Vec2> gaze;      // filtered
  std::vector<Vec2> gaze_raw;  // recorded samples (valid where gaze_valid)
  std::vector<std::uint8_t> gaze_valid;
  std::vector<Vec2> gaze_true;  // where the eye actually pointed (before tracker noise)
  bool success = false;         // the world's success predicate at the end (world.h)
  double progress = 0.0;
  nlohmann::json truth;  // the episode's meta/sim_truth.json entry
};

struct FrameImages {
  ImageRGB8 head, left_wrist, right_wrist;
};

class EpisodeGenerator {
 public:
  EpisodeGenerator(TaskId task, std::uint64_t seed, const SimOptions& options = {});
  ~EpisodeGenerator();
  EpisodeGenerator(EpisodeGenerator&&) noexcept;

  const EpisodeData& data() const;
  const SimOptions& options() const;
  // World primitives of frame `frame` (table objects and both arms, from the recorded state),
  // for rendering with any Camera (e.g. a fisheye for raw recordings).
  std::vector<Prim> world_at(int frame) const;
  // Renders the three views of frame `frame`; images are (re)sized as needed.
  void render(int frame, FrameImages& out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

using FrameCallback = std::function<void(int frame, const FrameImages& images)>;

// Plans the episode and, when `on_frame` is set, renders and hands over each frame in order.
EpisodeData generate_episode(TaskId task, std::uint64_t seed, const SimOptions& options = {},
                             const FrameCallback& on_frame = nullptr);

// Seed convention: suites that make training data use suite seeds below kFirstEvalSeed (2^31);
// closed-loop evaluation uses seeds at and above it, so no evaluated episode was trained on.
inline constexpr std::uint64_t kFirstEvalSeed = 1ull << 31;

// Per-episode seed used by the suite writer: derived from the suite seed, task and index.
std::uint64_t episode_seed(std::uint64_t suite_seed, TaskId task, int index);

// First frame i such that the maximum absolute right-arm joint speed (6 joints, backward
// difference (q[i] - q[i-1]) * fps) exceeds threshold at frames i, i+1 and i+2; -1 if none.
int detect_movement_onset(const std::vector<std::array<double, 14>>& state, int fps, double threshold = 0.5,
                          int arm = 0);

}  // namespace gp::sim
