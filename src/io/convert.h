#pragma once
// LeRobot format conversion (`gazeprompt convert`): v3.0 <-> v2.1 (and a rewrite within one
// version). Every numeric column (timestamps and task_index included), the tasks in their
// task_index order, the per-episode stats the source stores and every extra file under meta/
// are kept; videos keep their compressed packets wherever the target layout allows:
//   -> v2.1: one MP4 per episode and camera; an episode whose first frame is a keyframe (and
//            whose stream reorders no frames) is copied, any other is decoded and re-encoded;
//   -> v3.0: one MP4 per camera; its episodes are concatenated by copying when every one
//            starts on a keyframe and all files share codec parameters, else the camera's
//            episodes are all re-encoded.
// Every re-encode is reported through `log` and counted. ExtraFeature adds computed columns
// (prompt export's observation.gaze_heatmap).
//
// Atomic and restartable: the output is built in a hidden temporary directory beside --out
// and renamed into place at the end; an existing --out is refused; a rerun after a killed run
// starts over and first removes the dead run's temporary directory.
//
// Errors: gp::UserError naming the file, field or value; nothing appears at --out.
// Not thread-safe (one conversion per call).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/shard.h"
#include "io/lerobot.h"

namespace gp::io {

// A numeric feature added by the conversion, computed per episode from the source's columns
// (default columns included); must return length * spec.dim values.
struct ExtraFeature {
  FeatureSpec spec;
  std::function<std::vector<double>(const std::map<std::string, Column>& columns, std::int64_t length)>
      compute;
};

struct ConvertOptions {
  std::filesystem::path in;
  std::filesystem::path out;
  std::string to = "v2.1";  // "v3.0" or "v2.1"
  // Cameras whose videos are not written (their stats and info block are copied): the caller
  // writes them itself (prompt export).
  std::vector<std::string> omit_videos;
  std::function<void(const std::string&)> log;  // one line per event; may be empty
  std::vector<ExtraFeature> extra_features;     // appended after the source's features
  // Only this shard's episodes (core/shard.h: a contiguous range), renumbered from 0; a
  // shard other than 1/1 also writes meta/gazeprompt_shard.json (io/merge.h) for the merge,
  // and keeps only its episodes' entries of per-episode meta JSON files (io/merge.h).
  Shard shard{};
};

struct ConvertSummary {
  std::string from;
  std::int64_t episodes = 0;
  std::int64_t frames = 0;
  std::int64_t videos_copied = 0;     // (episode, camera) pairs whose packets were copied
  std::int64_t videos_reencoded = 0;  // (episode, camera) pairs decoded and re-encoded
  std::int64_t stale_removed = 0;     // temporary directories of dead earlier runs removed
  double seconds = 0.0;
};

ConvertSummary convert_dataset(const ConvertOptions& options);

}  // namespace gp::io
