#include "io/convert.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "io/dataset_copy.h"
#include "io/lerobot.h"
#include "io/lerobot_meta.h"
#include "io/merge.h"
#include "io/video.h"

namespace gp::io {
namespace fs = std::filesystem;

ConvertSummary convert_dataset(const ConvertOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string to = parse_codebase_version(o.to);
  std::error_code ec;
  if (fs::exists(o.out, ec)) throw UserError(o.out.string() + ": already exists; not overwritten");
  const LeRobotDataset ds = LeRobotDataset::open(o.in);
  if (fs::weakly_canonical(o.in, ec) == fs::weakly_canonical(o.out, ec))
    throw UserError("--out must differ from --in");
  ConvertSummary summary;
  summary.from = ds.codebase_version();
  const std::string info_file = (o.in / "meta/info.json").string();

  DatasetSpec spec = detail::carried_spec(ds, to);
  for (const auto& x : o.extra_features) {
    if (ds.has_feature(x.spec.name)) {
      throw UserError(info_file + ": feature '" + x.spec.name + "' already exists; not added again");
    }
    spec.features.push_back(x.spec);
  }
  for (const auto& k : o.omit_videos) {
    if (!spec.video_info.count(k)) spec.video_info[k] = nlohmann::json::object();
  }
  spec.omit_videos = o.omit_videos;
  const std::int64_t first = o.shard.begin(ds.num_episodes()), last = o.shard.end(ds.num_episodes());
  if (first == last)
    throw UserError("--shard " + o.shard.to_string() + ": selects none of the " +
                    std::to_string(ds.num_episodes()) + " episodes of " + o.in.string());

  // Copy or re-encode, per camera (v3.0 target) or per episode and camera (v2.1 target).
  auto omitted = [&](const std::string& key) {
    return std::find(o.omit_videos.begin(), o.omit_videos.end(), key) != o.omit_videos.end();
  };
  std::map<std::string, bool> copy_camera;
  if (to == "v3.0") {
    for (const auto& c : ds.cameras()) {
      if (omitted(c.key)) continue;
      std::vector<std::pair<std::string, LeRobotDataset::VideoLocation>> windows;
      for (std::int64_t e = first; e < last; ++e)
        windows.emplace_back("episode " + std::to_string(e), ds.video_location(e, c.key));
      std::string why;
      const bool copy = detail::copyable_as_one_stream(windows, why);
      copy_camera[c.key] = copy;
      if (!copy && o.log) o.log("re-encoding every episode of " + c.key + " (" + why + ")");
    }
  }

  const std::int64_t stale = remove_stale_temps(o.out, o.log);
  summary.stale_removed = stale;
  LeRobotWriter writer(o.out, spec);
  for (std::int64_t e = first; e < last; ++e) {
    std::map<std::string, std::vector<double>> computed;
    if (!o.extra_features.empty()) {
      const auto cols = ds.read_columns(e);
      for (const auto& x : o.extra_features) computed[x.spec.name] = x.compute(cols, ds.episode(e).length);
    }
    EpisodeInput in = detail::carried_episode(ds, e, spec, std::move(computed), {}, first > 0);
    for (const auto& c : ds.cameras()) {
      if (omitted(c.key)) continue;
      const auto loc = ds.video_location(e, c.key);
      const VideoSegment seg =
          to == "v3.0" ? VideoSegment{loc.file, loc.from_s, loc.to_s, copy_camera[c.key]}
                       : detail::episode_segment(loc, "episode " + std::to_string(e) + " of " + c.key, o.log);
      in.videos[c.key] = seg;
    }
    const auto reencoded = writer.add_episode(in);
    summary.videos_reencoded += static_cast<std::int64_t>(reencoded.size());
    summary.videos_copied += static_cast<std::int64_t>(in.videos.size() - reencoded.size());
    summary.frames += in.length;
    ++summary.episodes;
  }
  for (const auto& [rel, path] : detail::extra_meta_files(o.in)) {
    if (o.shard.whole()) {
      writer.add_meta_copy(rel, path);
    } else if (rel != kShardManifest) {
      // A shard keeps its own episodes' entries of per-episode files (sim_truth.json).
      std::optional<nlohmann::json> sliced;
      if (fs::path(rel).extension() == ".json")
        sliced = detail::slice_episode_meta(read_json_file(path), ds.num_episodes(), first, last);
      if (sliced)
        writer.add_meta_file(rel, *sliced);
      else
        writer.add_meta_copy(rel, path);
    }
  }
  if (!o.shard.whole())
    writer.add_meta_file(kShardManifest, shard_manifest(o.shard, o.in, ds.num_episodes()));
  writer.finalize();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace gp::io
