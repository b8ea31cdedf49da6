#pragma once
// `gazeprompt register`: a raw teleoperation recording (prompt/raw_recording.h) -> a v3.0 LeRobot
// dataset with observation.gaze (paper `app:gaze_projection`).
//
// Per episode: every gaze ray is registered to the left-cropped square view
// (core/geometry.h register_gaze); rays that miss (blink/dropout lines with valid=false, or a
// ray outside the sphere, panorama, lens or view) are gaps. The trace is filtered
// (core/smoother.h: none | kalman | rts) in the paper's units (pixels of a 2160-px crop: view
// pixels x 2160 / view width) and written back in view pixels. Output features:
//   observation.state [state_dim] float32, action [action_dim] float32,
//   observation.gaze [2] float32 (x, y; view pixels; always finite),
//   observation.gaze_valid [1] bool (the frame had a registered ray),
//   observation.images.<head_camera> (the view, calibration view size),
//   observation.images.<wrist camera> for each wrist video.
// meta/gazeprompt_registration.json records the calibration, the filter and per-episode counts
// (registered / each failure status / rejected / lost).
//
// Errors: gp::UserError naming the file and field; nothing is left at `out` on failure.

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/geometry.h"
#include "core/kalman.h"
#include "core/shard.h"
#include "core/smoother.h"
#include "io/lerobot.h"
#include "prompt/raw_recording.h"

namespace gp::prompt {

// The gaze filter's defaults, in pixels of the 2160-px crop. Eye-tracker samples are noisier
// and far more agile than a rolling ball, so these are not the ball cue's (see
// docs/registration.md): 20 px std measurement noise, sigma_a 8000 px/s^2 (saccades pass in a
// few frames), a 540 px gate (a quarter of the view) and 12 frames of coasting.
KalmanConfig gaze_kalman_defaults();

struct RegisterOptions {
  std::filesystem::path recording;
  std::filesystem::path calibration;  // empty: the recording's own calibration reference
  std::filesystem::path out;
  TraceFilter filter = TraceFilter::kKalman;
  KalmanConfig kalman = gaze_kalman_defaults();
  io::VideoOptions video;       // dataset video encoding (LeRobot's AV1 defaults)
  std::string format = "v3.0";  // LeRobot codebase_version written: v3.0 or v2.1
  bool progress = false;
  // Only this shard (core/shard.h) of the recording's episodes, in recording order, renumbered
  // from 0, with meta/gazeprompt_shard.json for `gazeprompt merge` (io/merge.h). A shard that
  // selects no episode is a UserError.
  Shard shard{};
};

struct RegisterSummary {
  std::int64_t episodes = 0;
  std::int64_t frames = 0;
  std::int64_t registered = 0;                   // frames with gaze_valid = true
  std::map<std::string, std::int64_t> failures;  // status name -> frames ("invalid_sample" for valid=false)
  std::int64_t rejected = 0;
  std::int64_t lost = 0;
};

RegisterSummary register_recording(const RegisterOptions& options);

// The registered (unfiltered) gaze of one episode: view pixels where the ray registered
// (status kOk), nullopt elsewhere; `failures` counts the others by status name.
std::vector<std::optional<Vec2>> register_episode_gaze(
    const Calibration& c, const std::vector<RawGazeSample>& gaze,
    std::map<std::string, std::int64_t>* failures = nullptr);

}  // namespace gp::prompt
