#pragma once
// Raw VR-teleoperation recordings (layout in docs/registration.md) and a writer that derives one
// from a simulated LeRobot dataset, so that registration can be checked against the truth.
//
// RAWDIR/
//   recording.json        {"format": "gazeprompt-raw-recording", "version": 1, "fps": 15,
//                          "robot_type": "aloha", "calibration": "calibration.json",
//                          "head_camera": "cam_high", "wrist_cameras": ["cam_left_wrist", ...],
//                          "state_dim": 14, "action_dim": 14, "state_names": null|[...],
//                          "action_names": null|[...],
//                          "episodes": [{"dir": "episode_000000", "task": "...", "frames": 120}]}
//   calibration.json      the calibration reference (prompt/calibration.h)
//   episode_000000/
//     head.mp4            side-by-side stereo fisheye frames (calibration raw.width x height)
//     gaze.jsonl          one line per head frame, in order:
//                         {"frame": 0, "t": 0.0, "valid": true,
//                          "origin": [x, y, z], "direction": [x, y, z]}   (headset frame, m)
//                         origin/direction are null when valid is false (blink, dropout)
//     robot.jsonl         one line per head frame: {"frame": 0, "t": 0.0, "state": [...],
//                          "action": [...]}
//     <wrist camera>.mp4  one per wrist camera, same frame count
// Timestamps t are seconds from the episode start on the recording clock (any monotonic clock;
// the filter uses their differences). Frame i of every stream belongs together.
//
// Errors: gp::UserError naming the file, line and field. Thread-safety: plain data + pure
// functions; the writer is single-threaded.

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/geometry.h"
#include "io/lerobot.h"

namespace gp::prompt {

struct RawEpisode {
  std::string dir;
  std::string task;
  std::int64_t frames = 0;
};

struct RawRecording {
  std::filesystem::path root;
  int fps = 30;
  std::string robot_type = "aloha";
  std::string calibration = "calibration.json";  // relative to root
  std::string head_camera = "cam_high";
  std::vector<std::string> wrist_cameras;
  int state_dim = 0;
  int action_dim = 0;
  nlohmann::json state_names = nullptr;
  nlohmann::json action_names = nullptr;
  std::vector<RawEpisode> episodes;

  std::filesystem::path episode_dir(const RawEpisode& e) const { return root / e.dir; }
  std::filesystem::path head_video(const RawEpisode& e) const { return root / e.dir / "head.mp4"; }
  std::filesystem::path wrist_video(const RawEpisode& e, const std::string& cam) const {
    return root / e.dir / (cam + ".mp4");
  }
};

struct RawGazeSample {
  std::int64_t frame = 0;
  double t_s = 0.0;
  bool valid = false;
  GazeRay ray;  // meaningful when valid
};

struct RawRobotSample {
  std::int64_t frame = 0;
  double t_s = 0.0;
  std::vector<double> state;
  std::vector<double> action;
};

RawRecording open_raw_recording(const std::filesystem::path& root);
nlohmann::json raw_recording_to_json(const RawRecording& r);
// Lines must be frames 0, 1, 2, ... in order.
std::vector<RawGazeSample> read_gaze(const RawRecording& r, const RawEpisode& e);
std::vector<RawRobotSample> read_robot(const RawRecording& r, const RawEpisode& e);

// --- raw recordings from simulated datasets -----------------------------------------------

struct RawWriteOptions {
  std::string head_key;        // camera key of the square head view; "" picks cam_high or the first
  Vec3 eye{-0.032, 0.0, 0.0};  // gaze-ray origin, headset frame (offset from the sphere centre)
  int crf = 12;                // H.264 quality of the written MP4s (near-lossless)
  bool progress = false;       // progress line on stderr
};

struct RawWriteSummary {
  std::int64_t episodes = 0;
  std::int64_t frames = 0;
  std::int64_t invalid_gaze = 0;  // frames written with valid=false
  std::string gaze_source;        // the dataset column the rays were computed from
};

// The default simulator calibration for a square view of view_size pixels: a Kannala-Brandt
// fisheye whose left eye (2 * view_size square) is cropped whole and scaled to the view, with
// the view's corners 88 degrees off-axis (inside the lens and the VR180 panorama).
Calibration sim_calibration(int view_size);

// Writes the raw recording of every episode of `sim_dataset` to `out` (must not exist; written
// to a temporary sibling and renamed). Head video: each raw side-by-side frame is rendered by
// inverse warping — every raw pixel inside the crop samples the square head view at
// raw_to_view(pixel centre) (bilinear); the right eye repeats the left (no disparity); pixels
// outside the crop are black. Gaze rays: the forward chain view_to_gaze_ray() from
// options.eye at the simulator's unfiltered gaze (column observation.gaze_raw when present,
// else meta/sim_truth.json episodes[].gaze_raw as `gazeprompt sim` writes it, else the
// filtered observation.gaze), valid where the sample exists (gaze_valid) and the chain
// succeeds. The calibration's view size must equal the head camera's size.
RawWriteSummary write_raw_recording(const io::LeRobotDataset& sim_dataset, const Calibration& calibration,
                                    const std::filesystem::path& out, const RawWriteOptions& options = {});

}  // namespace gp::prompt
