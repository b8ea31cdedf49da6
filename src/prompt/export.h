#pragma once
// `gazeprompt export`: the prompted dataset pi0 is fine-tuned on (paper `app:crosshair`,
// `app:cue_baselines`). Input v3.0 or v2.1; output `format` (v3.0 or v2.1). When the formats
// agree, the output is identical to the input except:
//   head videos            re-encoded (same codec, fps, frame count, timestamps) with the
//                          crosshair drawn on every frame that has a cue (v2.1: one MP4 per
//                          episode, each starting on a keyframe);
//   meta/stats.json        the head key's entry recomputed from the new frames (if present);
//   meta/episodes/**       v3.0: the head key's per-episode image stats columns recomputed;
//   meta/episodes_stats.jsonl  v2.1: the head key's per-episode entries recomputed;
//   meta/gazeprompt_cues.json  (new) the cue position used on every frame.
// Everything else (data/*.parquet, wrist videos, info.json, tasks, other meta files) is copied
// byte for byte. When they differ, the input is first converted (io/convert.h, head videos
// omitted) beside the output, and that conversion is the copy source.
//
// Cues (per frame, in the head image's own pixels):
//   gaze           the recorded observation.gaze; frames with observation.gaze_valid false get
//                  no crosshair (counted);
//   kalman-future, current, random, none
//                  core's CueSource (make_position_cue) fed the decoded head frames in order
//                  with their dataset timestamps, exactly as serving feeds it; one fresh source
//                  per episode, seeded seed + episode_index (random).
// Every frame goes through one core CueStream per episode (core/cue_stream.h, the path serving
// draws through too), the dataset mechanics (decode/encode threads, stats, conversion, atomic
// output: an interrupted export leaves no OUT) are io's rewrite_camera (io/edit.h).
//
// Errors: gp::UserError naming the file or value. Not thread-safe (one export per call).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/cue.h"
#include "core/image.h"
#include "core/shard.h"

namespace gp::io {
class LeRobotDataset;
}

namespace gp::prompt {

struct ExportOptions {
  std::filesystem::path in;
  std::filesystem::path out;
  std::string cue = "gaze";     // gaze | kalman-future | current | random | none
  std::string head_key;         // "" picks observation.images.cam_high, else the first camera
  std::string format = "v3.0";  // output codebase_version: v3.0 | v2.1
  unsigned long long seed = 0;
  double horizon_s = 0.541;  // kalman-future
  int queue_depth = 8;       // frames in flight between stages
  int encoder_threads = 0;   // 0: the encoder chooses
  bool progress = false;
  std::function<void(const std::string&)> log;  // conversion log lines (re-encodes); may be empty
  // Auxiliary-loss targets (paper's Gaze-Regularized VLA baseline): aux_grid > 0 adds the
  // feature observation.gaze_heatmap, float32 [aux_grid * aux_grid], row-major: a Gaussian
  // (sigma aux_sigma patch widths) of the recorded observation.gaze over the centres of an
  // aux_grid x aux_grid patch grid of the head image, summing to 1; all zeros on frames whose
  // observation.gaze_valid is false or whose gaze is not finite. The output then always goes
  // through conversion (data parquet and stats rewritten).
  int aux_grid = 0;
  double aux_sigma = 1.0;
  // Only this shard (core/shard.h) of the input's episodes, renumbered from 0 (always through
  // conversion, io/convert.h), with meta/gazeprompt_shard.json for `gazeprompt merge`. Each
  // episode's cue and frames are those of an unsharded export (the random cue is seeded with
  // seed + the input's episode index); the cue sidecar lists the shard's episodes and totals.
  Shard shard{};
};

// One frame's observation.gaze_heatmap (see ExportOptions::aux_grid); empty gaze -> zeros.
std::vector<float> gaze_heatmap(std::optional<Vec2> gaze_px, int image_width, int image_height, int grid,
                                double sigma);

struct ExportSummary {
  std::int64_t episodes = 0;
  std::int64_t frames = 0;
  std::int64_t drawn = 0;         // frames that carry a crosshair
  std::int64_t no_cue = 0;        // frames whose cue was empty (cue source gave no point)
  std::int64_t invalid_gaze = 0;  // cue gaze: frames skipped because gaze_valid was false
  std::int64_t outside = 0;       // cue point outside the image (not drawn)
  std::int64_t files_copied = 0;
  std::int64_t videos_encoded = 0;
  std::int64_t videos_converted_copied = 0;     // format change: other cameras' episode videos copied
  std::int64_t videos_converted_reencoded = 0;  // ... and re-encoded
  double seconds = 0.0;
  std::string head_key;
  std::string encoder;
};

ExportSummary export_dataset(const ExportOptions& options);

// The recorded gaze of an episode, frame by frame: observation.gaze, nullopt where
// observation.gaze_valid is false. UserError naming the dataset without observation.gaze.
std::vector<std::optional<Vec2>> recorded_gaze(const io::LeRobotDataset& dataset, std::int64_t episode);
// The cue source export runs episode `episode` through (inside a CueStream): "gaze" is the
// recorded gaze; the others are make_position_cue with seed + episode and horizon_s.
std::unique_ptr<CueSource> export_cue_source(const io::LeRobotDataset& dataset, std::int64_t episode,
                                             const std::string& cue, unsigned long long seed,
                                             double horizon_s);

// Names accepted by --cue.
const std::vector<std::string>& export_cue_names();

// The per-frame cue positions of an exported dataset's sidecar: points[episode][frame].
struct CueSidecar {
  std::string cue;
  std::string head_key;
  std::filesystem::path source;
  unsigned long long seed = 0;
  double horizon_s = 0.541;
  std::vector<std::int64_t> episode_index;
  std::vector<std::vector<std::optional<Vec2>>> points;
};
CueSidecar read_cue_sidecar(const std::filesystem::path& dataset);

}  // namespace gp::prompt
