#pragma once
// Writes a synthetic suite as a real LeRobot v3.0 dataset through gp::io::LeRobotWriter.
//
// Features: observation.state / action float32 [14] (robot.h joint names), observation.gaze
// float32 [2] ["x","y"] (filtered, head pixels), observation.gaze_valid bool [1]; videos
// observation.images.cam_high (head_size square), observation.images.cam_left_wrist and
// observation.images.cam_right_wrist (wrist_width x wrist_height). Episodes are written task by
// task in the order given, `episodes_per_task` each; episode e of task T uses
// episode_seed(seed, T, e). meta/sim_truth.json holds the ground truth (docs/sim.md).
// Encoders run single-threaded, so the same options give the same bytes.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "io/lerobot.h"
#include "sim/episode.h"

namespace gp::sim {

struct SuiteOptions {
  std::filesystem::path out;
  std::vector<TaskId> tasks = all_tasks();
  int episodes_per_task = 8;
  std::uint64_t seed = 0;
  SimOptions sim;
  io::VideoCodec codec = io::VideoCodec::kAv1;
  std::string format = "v3.0";  // LeRobot codebase_version written: v3.0 or v2.1
  // Suites are training data: a seed at or above kFirstEvalSeed (the evaluation range) is
  // refused unless this is set.
  bool allow_eval_seeds = false;
};

struct SuiteSummary {
  int episodes = 0;
  std::int64_t frames = 0;
  double seconds = 0.0;  // wall time
};

// Parses "all" or a comma-separated list "t1,t3"; throws gp::UserError naming a bad entry.
std::vector<TaskId> parse_task_list(const std::string& list);

// The dataset layout of a suite (features and cameras above); without gaze for recorded
// rollouts, which have no operator.
io::DatasetSpec suite_dataset_spec(const SimOptions& sim, io::VideoCodec codec, bool with_gaze = true);

// Throws gp::UserError for bad options (existing output, non-positive sizes...).
SuiteSummary write_suite(const SuiteOptions& options,
                         const std::function<void(const std::string&)>& log = nullptr);

}  // namespace gp::sim
