#pragma once
// Merging shard datasets (`gazeprompt merge`, docs/scale-out.md): several LeRobot datasets
// (v3.0 or v2.1, mixed) become one, in either format.
//
//   - Episodes are renumbered 0..E-1 in input order: shards written with `--shard I/N`
//     (meta/gazeprompt_shard.json, below) are put in shard order whatever the order of `in`,
//     and must then be a complete set of one run (all I of the same N and source, each once);
//     datasets without a manifest keep the order of `in`. Mixing the two is refused.
//   - Tasks are unified: the output's table is every input's tasks in task_index order, first
//     occurrence wins; task_index columns are remapped.
//   - Every numeric column is carried exactly (timestamps included); the per-episode stats each
//     input stores are kept; meta/stats.json (v3.0) is recomputed: numeric features exactly
//     from all frames (count, mean, population std, min, max, linearly interpolated quantiles),
//     cameras from the per-episode entries (count-weighted means, pooled variance, extreme
//     min/max; quantiles as count-weighted means of the episodes' quantiles, as lerobot
//     aggregates them: not the quantiles of the pooled frames).
//   - Videos keep their compressed packets wherever the output allows (io/convert.h's rules):
//     v2.1 out: per episode, when the episode starts on a keyframe; v3.0 out: per camera, when
//     every episode of every input starts on a keyframe and all share codec parameters. Else
//     decoded and re-encoded with the first input's recorded settings (logged).
//   - Other files under meta/: a JSON file with one entry per episode ({"episodes": [{
//     "episode_index": 0, ...}, ...]}, for each input exactly its episodes: sim_truth.json,
//     gazeprompt_registration.json, gazeprompt_cues.json, whose integer "summary" totals are
//     summed) that every input has is concatenated, renumbered; any
//     other file must be identical in every input that has it and is copied once. The shard
//     manifests are not copied.
//
// Atomic and restartable like convert: built in a hidden temporary directory beside `out`,
// renamed at the end; an existing `out` is refused; a rerun removes a dead run's temporary.
// Errors: gp::UserError naming the input, field or value; nothing appears at `out`.
// Not thread-safe (one merge per call).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/shard.h"

namespace gp::io {

// meta/<kShardManifest> of a shard dataset:
//   {"format": "gazeprompt-shard", "shard": "I/N", "index": I, "count": N,
//    "source": "<source as given>", "source_episodes": [begin, end), "source_total_episodes": T}
inline constexpr const char* kShardManifest = "gazeprompt_shard.json";
nlohmann::json shard_manifest(const Shard& shard, const std::filesystem::path& source,
                              std::int64_t source_episodes);

struct MergeOptions {
  std::vector<std::filesystem::path> in;
  std::filesystem::path out;
  std::string to;                               // "v3.0" or "v2.1"; empty: the first input's format
  std::function<void(const std::string&)> log;  // one line per event; may be empty
};

struct MergeSummary {
  std::string to;
  std::int64_t inputs = 0;
  std::int64_t episodes = 0;
  std::int64_t frames = 0;
  std::int64_t tasks = 0;
  std::int64_t videos_copied = 0;     // (episode, camera) pairs whose packets were copied
  std::int64_t videos_reencoded = 0;  // (episode, camera) pairs decoded and re-encoded
  std::int64_t stale_removed = 0;
  double seconds = 0.0;
};

MergeSummary merge_datasets(const MergeOptions& options);

}  // namespace gp::io
