#pragma once
// Summary of a LeRobot dataset, as printed by `gazeprompt info`, and the checks that make the
// summary true: what it reports from meta/info.json is compared with what the files hold.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/lerobot.h"

namespace gp::io {

// How much of the dataset describe_dataset() reads to check it.
enum class InfoDepth {
  // Every episode's numeric columns (all of them: dtype/shape against info.json, row count
  // against the episode's length, the `index` start), info.json's total_episodes/total_frames
  // against the episodes metadata, and the first frame of each camera's first episode (decodes,
  // size as declared).
  kSummary,
  // kSummary plus every frame of every camera of every episode (`info --check`): each episode's
  // video holds its length in frames, every frame of the declared size.
  kEveryFile,
};

// {"root", "codebase_version", "robot_type", "fps", "total_episodes", "total_frames",
//  "features" (info.json's), "cameras": [{key, width, height, codec}], "tasks": [..],
//  "gaze_coverage": fraction of frames with a valid gaze sample (observation.gaze_valid when
//  present, else frames whose observation.gaze is finite) over the episodes that read
//  cleanly, or null without gaze features or when no episode read cleanly,
//  "depth": "summary" | "every-file",
//  "problems": [strings]}: each problem names the file (and episode, column or camera) and the
// two values that disagree. A healthy dataset has no problems. Metadata that cannot be parsed
// at all fails earlier, in LeRobotDataset::open().
nlohmann::json describe_dataset(const LeRobotDataset& ds, InfoDepth depth = InfoDepth::kSummary);

// Human-readable rendering of describe_dataset()'s result (problems last, one per line).
std::string describe_text(const nlohmann::json& summary);

}  // namespace gp::io
