#pragma once
// Summary of a LeRobot dataset, as printed by `gazeprompt info`.

#include <nlohmann/json.hpp>

#include <string>

#include "io/lerobot.h"

namespace gp::io {

// Fraction of frames with a valid gaze sample: observation.gaze_valid when present, else
// frames whose observation.gaze is finite. Returns null (json) when the dataset has no gaze.
nlohmann::json gaze_coverage(const LeRobotDataset& ds);

// {"root", "codebase_version", "robot_type", "fps", "total_episodes", "total_frames",
//  "features" (info.json's), "cameras": [{key, width, height, codec}], "tasks": [..],
//  "gaze_coverage": fraction or null}. Reads every episode's gaze columns.
nlohmann::json describe_dataset(const LeRobotDataset& ds);

// Human-readable rendering of describe_dataset()'s result.
std::string describe_text(const nlohmann::json& summary);

}  // namespace gp::io
