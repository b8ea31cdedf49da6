#pragma once
// Frozen-feature extraction as a per-episode command (`gazeprompt features`, docs/scale-out.md)
// and the merge of its shards. This header has no torch types.
//
// extract_features() fills a FeatureCache (train/feature_cache.h) rooted at `out` for every
// episode of `shard` (core/shard.h: a contiguous range of the dataset's episodes, by
// position): OUT/<key>/ep<episode_index>.pt, [K,196,Dv] float16 tokens, the files
// `gazeprompt train --cache OUT` reads. The key is the same for every shard of one dataset and
// encoder. Frames: with all_frames every frame; otherwise the frames a training run with
// `--seed seed` and a `window`-frame predictor reads (the windows of the episode's sampled
// timesteps for both the training seed and the validation seed seed + 1, so whichever split
// the episode lands in, train computes nothing; at most 2 x 80 x window frames per episode). A tiny encoder
// is saved to OUT/encoder/ (as a training run saves it). OUT/features.json (kFeatureManifest), written last
// and atomically, marks the shard complete:
//   {"format": "gazeprompt-features", "key", "encoder": {...}, "dataset": "<path as given>",
//    "shard": "I/N", "index", "count", "episodes": [episode indices], "frames": total,
//    "frame_rule": "all" | {"seeds": [seed, seed + 1], "window": window}}
// A rerun into the same OUT after a kill keeps the episode files already written (each is
// written atomically) and computes the rest.
//
// merge_feature_shards(): the union of the episode files of a complete set of shards of one
// run (same key and N, each I once) in a new directory `out` (which must not exist), built in
// `out`.tmp-<pid> and renamed; the manifest lists every episode and "shard": "0/1".
//
// Errors: gp::UserError naming the directory, file or value. Not thread-safe.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/shard.h"

namespace gp::train {

inline constexpr const char* kFeatureManifest = "features.json";

struct FeatureExtractOptions {
  std::filesystem::path dataset;
  std::filesystem::path out;
  std::string clip_dir;          // real CLIP weights; empty: `encoder`
  std::string encoder = "tiny";  // as `gazeprompt train --encoder`
  bool bf16_features = false;    // as `gazeprompt train --bf16-features`
  std::string camera;            // head camera key; empty: the cam_high/head camera
  Shard shard{};
  bool all_frames = false;
  std::uint64_t seed = 0;  // as `gazeprompt train --seed`
  int window = 3;          // the predictor's frames per sample (PredictorConfig::num_frames)
  std::function<void(const std::string&)> log;  // one line per episode; may be empty
};

struct FeatureExtractSummary {
  std::string key;
  std::int64_t episodes = 0;
  std::int64_t frames = 0;           // frames cached for the shard's episodes
  std::int64_t frames_computed = 0;  // of those, encoded now (the rest were already cached)
  std::int64_t bytes_per_frame = 0;  // stored token bytes per frame (196 * Dv * 2)
  double seconds = 0.0;
};

FeatureExtractSummary extract_features(const FeatureExtractOptions& options);

struct FeatureMergeSummary {
  std::string key;
  std::int64_t shards = 0;
  std::int64_t episodes = 0;
};

FeatureMergeSummary merge_feature_shards(const std::vector<std::filesystem::path>& in,
                                         const std::filesystem::path& out);

}  // namespace gp::train
