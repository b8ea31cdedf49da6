#include "train/feature_shards.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <set>
#include <system_error>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "model/device.h"
#include "train/encoder_choice.h"
#include "train/feature_cache.h"

namespace gp::train {
namespace fs = std::filesystem;

FeatureExtractSummary extract_features(const FeatureExtractOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  auto source = open_lerobot_gaze(o.dataset, o.camera);
  std::unique_ptr<model::FrozenEncoders> enc;
  const nlohmann::json encoder =
      prepare_encoders({o.clip_dir, o.encoder, o.bf16_features}, o.out, model::default_device(), enc);
  FeatureCache cache(o.out, *enc, *source);
  FeatureExtractSummary s;
  s.key = cache.key();
  if (o.window < 1) throw UserError("--window must be >= 1, got " + std::to_string(o.window));
  const nlohmann::json frame_rule =
      o.all_frames ? nlohmann::json("all")
                   : nlohmann::json{{"seeds", {o.seed, o.seed + 1}}, {"window", o.window}};
  const fs::path manifest_path = o.out / kFeatureManifest;
  if (fs::exists(manifest_path)) {
    const auto old = read_json_file(manifest_path);
    if (old.value("key", "") != s.key || old.value("shard", "") != o.shard.to_string() ||
        old.value("frame_rule", nlohmann::json()) != frame_rule)
      throw UserError(manifest_path.string() + ": holds shard " + old.value("shard", std::string("?")) +
                      " with key " + old.value("key", std::string("?")) + " (frames " +
                      old.value("frame_rule", nlohmann::json()).dump() + "), not shard " +
                      o.shard.to_string() + " with key " + s.key + " (frames " + frame_rule.dump() +
                      "); use another --out");
  }
  const auto& episodes = source->episodes();
  const auto n = static_cast<std::int64_t>(episodes.size());
  nlohmann::json list = nlohmann::json::array();
  for (std::int64_t i = o.shard.begin(n); i < o.shard.end(n); ++i) {
    const GazeEpisode& ep = episodes[static_cast<std::size_t>(i)];
    std::set<std::int64_t> wanted;
    if (o.all_frames) {
      for (std::int64_t f = 0; f < ep.length; ++f) wanted.insert(f);
    } else {
      for (std::uint64_t seed : {o.seed, o.seed + 1})
        for (const Sample& t : sample_timesteps(episodes, {ep.episode_index}, seed))
          for (std::int64_t f : window_frames(t.frame, o.window)) wanted.insert(f);
    }
    const std::vector<std::int64_t> frames(wanted.begin(), wanted.end());
    const std::int64_t before = cache.frames_computed();
    cache.ensure(ep.episode_index, frames);
    s.frames += static_cast<std::int64_t>(frames.size());
    ++s.episodes;
    list.push_back(ep.episode_index);
    if (o.log)
      o.log("episode " + std::to_string(ep.episode_index) + ": " +
            std::to_string(cache.frames_computed() - before) + " of " + std::to_string(frames.size()) +
            " frames encoded (episode length " + std::to_string(ep.length) + ")");
  }
  s.frames_computed = cache.frames_computed();
  s.bytes_per_frame = 196 * enc->vision_width() * 2;
  write_json_atomic(manifest_path, nlohmann::json{{"format", "gazeprompt-features"},
                                                  {"key", s.key},
                                                  {"encoder", encoder},
                                                  {"dataset", o.dataset.string()},
                                                  {"shard", o.shard.to_string()},
                                                  {"index", o.shard.index},
                                                  {"count", o.shard.count},
                                                  {"episodes", list},
                                                  {"frames", s.frames},
                                                  {"frame_rule", frame_rule}});
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

FeatureMergeSummary merge_feature_shards(const std::vector<fs::path>& in, const fs::path& out) {
  if (in.empty()) throw UserError("merge: no --in feature shards");
  std::error_code ec;
  if (fs::exists(out, ec)) throw UserError(out.string() + ": already exists; not overwritten");
  std::vector<nlohmann::json> manifests;
  std::map<std::int64_t, fs::path> by_index;
  for (const auto& dir : in) {
    const fs::path p = dir / kFeatureManifest;
    nlohmann::json m = read_json_file(p);
    if (m.value("format", "") != "gazeprompt-features" || !m.value("key", nlohmann::json()).is_string() ||
        !m.value("count", nlohmann::json()).is_number_integer() ||
        !m.value("index", nlohmann::json()).is_number_integer() ||
        !m.value("episodes", nlohmann::json()).is_array())
      throw UserError(p.string() +
                      ": not a gazeprompt feature-shard manifest (format, key, index, count, episodes)");
    const auto& first = manifests.empty() ? m : manifests.front();
    for (const char* key : {"key", "count", "frame_rule"}) {
      if (m.value(key, nlohmann::json()) != first.value(key, nlohmann::json()))
        throw UserError(p.string() + ": '" + key + "' is " + m.value(key, nlohmann::json()).dump() + ", " +
                        (in.front() / kFeatureManifest).string() + " has " +
                        first.value(key, nlohmann::json()).dump() +
                        " (shards of another dataset, encoder or run)");
    }
    const std::int64_t index = m["index"];
    if (by_index.count(index))
      throw UserError(dir.string() + " and " + by_index[index].string() + " are both shard " +
                      m.value("shard", std::string("?")));
    by_index[index] = dir;
    manifests.push_back(std::move(m));
  }
  const std::int64_t count = manifests.front()["count"];
  for (std::int64_t i = 0; i < count; ++i) {
    if (!by_index.count(i))
      throw UserError("feature shard " + Shard{i, count}.to_string() +
                      " is missing from --in (a merge needs all " + std::to_string(count) + ")");
  }
  const std::string key = manifests.front()["key"];
  remove_stale_temps(out);
  const fs::path tmp = temp_path_for(out);
  fs::create_directories(tmp / key);
  nlohmann::json episodes = nlohmann::json::array();
  std::int64_t frames = 0;
  try {
    for (std::int64_t i = 0; i < count; ++i) {
      const fs::path dir = by_index[i];
      const nlohmann::json& m = *std::find_if(manifests.begin(), manifests.end(),
                                              [&](const nlohmann::json& x) { return x["index"] == i; });
      for (const auto& e : m["episodes"]) {
        const std::string name = "ep" + std::to_string(e.get<std::int64_t>()) + ".pt";
        if (fs::exists(tmp / key / name))
          throw UserError(dir.string() + ": episode " + e.dump() + " is in two shards");
        if (!fs::is_regular_file(dir / key / name))
          throw UserError((dir / key / name).string() + ": listed in the manifest but missing");
        fs::copy_file(dir / key / name, tmp / key / name);
        episodes.push_back(e);
      }
      frames += m.value("frames", std::int64_t{0});
    }
    if (fs::is_directory(by_index[0] / "encoder"))
      fs::copy(by_index[0] / "encoder", tmp / "encoder", fs::copy_options::recursive);
    nlohmann::json merged = manifests.front();
    merged["shard"] = "0/1";
    merged["index"] = 0;
    merged["count"] = 1;
    merged["episodes"] = episodes;
    merged["frames"] = frames;
    merged["merged_from"] = count;
    write_json_atomic(tmp / kFeatureManifest, merged);
    commit_temp(tmp, out);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  return {key, count, static_cast<std::int64_t>(episodes.size())};
}

}  // namespace gp::train
