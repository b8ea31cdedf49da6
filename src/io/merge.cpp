#include "io/merge.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <system_error>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "io/dataset_copy.h"
#include "io/lerobot.h"
#include "io/lerobot_meta.h"
#include "io/video.h"

namespace gp::io {
namespace fs = std::filesystem;

nlohmann::json shard_manifest(const Shard& shard, const fs::path& source, std::int64_t source_episodes) {
  return {{"format", "gazeprompt-shard"},
          {"shard", shard.to_string()},
          {"index", shard.index},
          {"count", shard.count},
          {"source", source.string()},
          {"source_episodes", {shard.begin(source_episodes), shard.end(source_episodes)}},
          {"source_total_episodes", source_episodes}};
}

namespace {

struct Input {
  fs::path path;
  LeRobotDataset ds;
  std::optional<nlohmann::json> manifest;
};

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw UserError(p.string() + ": cannot read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The manifest of a shard dataset, validated against the dataset it describes.
std::optional<nlohmann::json> read_manifest(const fs::path& root, const LeRobotDataset& ds) {
  const fs::path p = root / "meta" / kShardManifest;
  if (!fs::exists(p)) return std::nullopt;
  const nlohmann::json m = read_json_file(p);
  const std::string f = p.string();
  if (!m.is_object() || m.value("format", "") != "gazeprompt-shard")
    throw UserError(f + ": field 'format' must be \"gazeprompt-shard\"");
  const std::int64_t count = detail::get_int(m, "count", f, 1);
  const std::int64_t index = detail::get_int(m, "index", f, 0);
  if (index >= count)
    throw UserError(f + ": index " + std::to_string(index) + " is not below count " + std::to_string(count));
  detail::get_int(m, "source_total_episodes", f, 0);
  const auto& range = m.value("source_episodes", nlohmann::json());
  if (!range.is_array() || range.size() != 2 || !range[0].is_number_integer() ||
      !range[1].is_number_integer())
    throw UserError(f + ": field 'source_episodes' must be [begin, end]");
  if (range[1].get<std::int64_t>() - range[0].get<std::int64_t>() != ds.num_episodes())
    throw UserError(f + ": source_episodes " + range.dump() + " says " +
                    std::to_string(range[1].get<std::int64_t>() - range[0].get<std::int64_t>()) +
                    " episodes, the dataset has " + std::to_string(ds.num_episodes()));
  if (!m.value("source", nlohmann::json()).is_string())
    throw UserError(f + ": field 'source' must be a string");
  return m;
}

// Inputs in merge order: shard order when every input is a shard (a complete set), else as given.
std::vector<Input> order_inputs(std::vector<Input> inputs) {
  const auto shards =
      std::count_if(inputs.begin(), inputs.end(), [](const Input& i) { return i.manifest.has_value(); });
  if (shards == 0) return inputs;
  if (shards != static_cast<std::ptrdiff_t>(inputs.size())) {
    const auto it =
        std::find_if(inputs.begin(), inputs.end(), [](const Input& i) { return !i.manifest.has_value(); });
    throw UserError(it->path.string() + ": has no meta/" + kShardManifest +
                    " but other inputs are shards; merge either the shards of one run or plain datasets");
  }
  const nlohmann::json& first = *inputs.front().manifest;
  const std::int64_t n = first.at("count").get<std::int64_t>();
  std::vector<const Input*> by_index(static_cast<std::size_t>(n), nullptr);
  for (const auto& in : inputs) {
    const nlohmann::json& m = *in.manifest;
    for (const char* key : {"count", "source", "source_total_episodes"}) {
      if (m.at(key) != first.at(key))
        throw UserError(in.path.string() + ": shard of another run: '" + key + "' is " + m.at(key).dump() +
                        ", " + inputs.front().path.string() + " has " + first.at(key).dump());
    }
    const auto i = static_cast<std::size_t>(m.at("index").get<std::int64_t>());
    if (by_index[i])
      throw UserError(in.path.string() + " and " + by_index[i]->path.string() + " are both shard " +
                      m.at("shard").get<std::string>());
    by_index[i] = &in;
  }
  std::vector<Input> ordered;
  for (std::int64_t i = 0; i < n; ++i) {
    if (!by_index[static_cast<std::size_t>(i)])
      throw UserError("shard " + Shard{i, n}.to_string() + " of " + first.at("source").get<std::string>() +
                      " is missing from --in (a merge of shards needs all " + std::to_string(n) + ")");
  }
  for (std::int64_t i = 0; i < n; ++i) {
    const Input* p = by_index[static_cast<std::size_t>(i)];
    auto it = std::find_if(inputs.begin(), inputs.end(), [&](const Input& x) { return &x == p; });
    ordered.push_back(std::move(*it));
  }
  return ordered;
}

// The part of a feature's info.json entry that must agree between inputs.
nlohmann::json feature_signature(const nlohmann::json& f) {
  nlohmann::json s = {{"dtype", f.value("dtype", "")}, {"shape", f.value("shape", nlohmann::json())}};
  if (f.value("dtype", "") != "video") s["names"] = f.value("names", nlohmann::json());
  return s;
}

void check_compatible(const Input& a, const Input& b) {
  const std::string what = b.path.string() + " cannot be merged with " + a.path.string() + ": ";
  if (a.ds.fps() != b.ds.fps())
    throw UserError(what + "fps " + std::to_string(b.ds.fps()) + " vs " + std::to_string(a.ds.fps()));
  const auto robot = [](const LeRobotDataset& d) {
    return d.info().value("robot_type", nlohmann::json()).dump();
  };
  if (robot(a.ds) != robot(b.ds)) throw UserError(what + "robot_type " + robot(b.ds) + " vs " + robot(a.ds));
  for (const auto& [name, f] : a.ds.features().items()) {
    if (!b.ds.has_feature(name)) throw UserError(what + "feature '" + name + "' missing");
    const auto sa = feature_signature(f), sb = feature_signature(b.ds.features()[name]);
    if (sa != sb) throw UserError(what + "feature '" + name + "' is " + sb.dump() + " vs " + sa.dump());
  }
  for (const auto& [name, f] : b.ds.features().items()) {
    if (!a.ds.has_feature(name)) throw UserError(what + "extra feature '" + name + "'");
  }
  for (std::size_t i = 0; i < a.ds.cameras().size(); ++i) {
    const auto &ca = a.ds.cameras()[i], &cb = b.ds.cameras()[i];
    if (ca.width != cb.width || ca.height != cb.height || ca.codec != cb.codec)
      throw UserError(what + "camera '" + ca.key + "' is " + std::to_string(cb.width) + "x" +
                      std::to_string(cb.height) + " " + cb.codec + " vs " + std::to_string(ca.width) + "x" +
                      std::to_string(ca.height) + " " + ca.codec);
  }
}

}  // namespace

MergeSummary merge_datasets(const MergeOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (o.in.empty()) throw UserError("merge: no --in datasets");
  std::error_code ec;
  if (fs::exists(o.out, ec)) throw UserError(o.out.string() + ": already exists; not overwritten");
  std::vector<Input> inputs;
  for (const auto& p : o.in) {
    if (fs::weakly_canonical(p, ec) == fs::weakly_canonical(o.out, ec))
      throw UserError("--out must differ from every --in");
    LeRobotDataset ds = LeRobotDataset::open(p);
    auto manifest = read_manifest(p, ds);
    inputs.push_back({p, std::move(ds), std::move(manifest)});
  }
  inputs = order_inputs(std::move(inputs));
  for (std::size_t i = 1; i < inputs.size(); ++i) check_compatible(inputs.front(), inputs[i]);

  MergeSummary summary;
  summary.inputs = static_cast<std::int64_t>(inputs.size());
  summary.to = o.to.empty() ? inputs.front().ds.codebase_version() : parse_codebase_version(o.to);
  DatasetSpec spec = detail::carried_spec(inputs.front().ds, summary.to);
  std::vector<std::vector<std::int64_t>> task_maps;
  spec.tasks.clear();
  for (auto& in : inputs) {
    if (&in != &inputs.front()) detail::carried_spec(in.ds, summary.to);  // same checks on every input
    std::vector<std::int64_t> map;
    for (const auto& t : in.ds.tasks()) {
      auto it = std::find(spec.tasks.begin(), spec.tasks.end(), t);
      map.push_back(it - spec.tasks.begin());
      if (it == spec.tasks.end()) spec.tasks.push_back(t);
    }
    task_maps.push_back(std::move(map));
  }
  summary.tasks = static_cast<std::int64_t>(spec.tasks.size());

  // v3.0 out: one stream per camera, so copying is all or nothing per camera.
  std::map<std::string, bool> copy_camera;
  if (summary.to == "v3.0") {
    for (const auto& c : spec.cameras) {
      std::vector<std::pair<std::string, LeRobotDataset::VideoLocation>> windows;
      for (const auto& in : inputs) {
        for (std::int64_t e = 0; e < in.ds.num_episodes(); ++e)
          windows.emplace_back(in.path.string() + " episode " + std::to_string(e),
                               in.ds.video_location(e, c.key));
      }
      std::string why;
      const bool copy = detail::copyable_as_one_stream(windows, why);
      copy_camera[c.key] = copy;
      if (!copy && o.log) o.log("re-encoding every episode of " + c.key + " (" + why + ")");
    }
  }

  // Extra meta files: per-episode JSON files in every input are concatenated; any other file
  // must be identical wherever present and is copied once.
  std::map<std::string, std::vector<fs::path>> meta_files;
  for (const auto& in : inputs) {
    for (const auto& [rel, path] : detail::extra_meta_files(in.path)) {
      if (rel != kShardManifest) meta_files[rel].push_back(path);
    }
  }
  std::map<std::string, fs::path> meta_copies;
  std::map<std::string, nlohmann::json> meta_concatenated;
  for (const auto& [rel, paths] : meta_files) {
    if (paths.size() == inputs.size() && fs::path(rel).extension() == ".json") {
      std::vector<nlohmann::json> parts;
      std::vector<std::int64_t> counts;
      for (std::size_t k = 0; k < inputs.size(); ++k) {
        parts.push_back(read_json_file(paths[k]));
        counts.push_back(inputs[k].ds.num_episodes());
      }
      if (auto joined = detail::concat_episode_meta(parts, counts)) {
        meta_concatenated[rel] = std::move(*joined);
        continue;
      }
    }
    for (const auto& p : paths) {
      if (file_bytes(p) != file_bytes(paths.front()))
        throw UserError(
            p.string() + " differs from " + paths.front().string() +
            "; merge copies meta files that are identical in every input and concatenates per-episode "
            "JSON files ({\"episodes\": [{\"episode_index\": 0, ...}, ...]}) present in every input");
    }
    meta_copies[rel] = paths.front();
  }

  summary.stale_removed = remove_stale_temps(o.out, o.log);
  LeRobotWriter writer(o.out, spec);
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    const Input& in = inputs[k];
    for (std::int64_t e = 0; e < in.ds.num_episodes(); ++e) {
      EpisodeInput ep = detail::carried_episode(in.ds, e, spec, {}, task_maps[k], /*renumbered=*/true);
      for (const auto& c : spec.cameras) {
        const auto loc = in.ds.video_location(e, c.key);
        const std::string label = in.path.string() + " episode " + std::to_string(e) + " of " + c.key;
        ep.videos[c.key] = summary.to == "v3.0"
                               ? VideoSegment{loc.file, loc.from_s, loc.to_s, copy_camera[c.key]}
                               : detail::episode_segment(loc, label, o.log);
      }
      const auto reencoded = writer.add_episode(ep);
      summary.videos_reencoded += static_cast<std::int64_t>(reencoded.size());
      summary.videos_copied += static_cast<std::int64_t>(ep.videos.size() - reencoded.size());
      summary.frames += ep.length;
      ++summary.episodes;
    }
  }
  for (const auto& [rel, path] : meta_copies) writer.add_meta_copy(rel, path);
  for (const auto& [rel, j] : meta_concatenated) writer.add_meta_file(rel, j);
  writer.finalize();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace gp::io
