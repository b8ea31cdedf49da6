#include "io/dataset_copy.h"

#include <algorithm>
#include <cerrno>
#include <set>
#include <system_error>

#include "core/error.h"
#include "core/json_file.h"
#include "io/lerobot_meta.h"
#include "io/video.h"

namespace gp::io::detail {
namespace fs = std::filesystem;

namespace {
const std::set<std::string> kDefaultColumns = {"timestamp", "frame_index", "episode_index", "index",
                                               "task_index"};
}  // namespace

bool is_format_meta(const std::string& rel) {
  static const std::set<std::string> kFiles = {"info.json",   "stats.json",     "tasks.parquet",
                                               "tasks.jsonl", "episodes.jsonl", "episodes_stats.jsonl"};
  return kFiles.count(rel) || rel.rfind("episodes/", 0) == 0;
}

DatasetSpec carried_spec(const LeRobotDataset& ds, const std::string& to) {
  const std::string info_file = (ds.root() / "meta/info.json").string();
  DatasetSpec spec;
  spec.codebase_version = to;
  spec.fps = ds.fps();
  spec.robot_type = ds.info().value("robot_type", nlohmann::json()).is_string()
                        ? ds.info()["robot_type"].get<std::string>()
                        : "";
  // info.json's own order (LeRobotDataset::features() sorts by name).
  const nlohmann::ordered_json ordered = read_json_file<nlohmann::ordered_json>(ds.root() / "meta/info.json");
  for (const auto& [name, f] : ordered.at("features").items()) {
    const std::string dtype =
        f.contains("dtype") && f["dtype"].is_string() ? f["dtype"].get<std::string>() : "";
    if (dtype == "video" || kDefaultColumns.count(name)) continue;
    if (dtype == "image" || dtype == "string") {
      throw UserError(info_file + ": feature '" + name + "' has dtype '" + dtype +
                      "', which convert does not carry");
    }
    if (dtype != "float32" && dtype != "float64" && dtype != "int64" && dtype != "bool") {
      throw UserError(info_file + ": feature '" + name + "' has dtype '" + dtype +
                      "'; convert writes float32, float64, int64 and bool features");
    }
    const auto& shape = f.at("shape");
    if (!shape.is_array() || shape.size() != 1) {
      throw UserError(info_file + ": feature '" + name + "' has shape " + shape.dump() +
                      "; convert needs 1-D shapes");
    }
    spec.features.push_back(
        {name, dtype, shape[0].get<std::int64_t>(),
         f.contains("names") ? nlohmann::json::parse(f["names"].dump()) : nlohmann::json()});
  }
  for (const char* d : {"timestamp", "frame_index", "episode_index", "index", "task_index"}) {
    if (!ds.has_feature(d)) throw UserError(info_file + ": default column '" + std::string(d) + "' missing");
  }
  for (const auto& c : ds.cameras()) {
    spec.cameras.push_back({c.key, c.width, c.height, c.codec});
    const auto& finfo = ds.features()[c.key];
    if (finfo.contains("info") && finfo["info"].is_object()) spec.video_info[c.key] = finfo["info"];
  }
  if (!ds.cameras().empty()) {
    const auto& c = ds.cameras().front();
    spec.video.codec = c.codec == "h264" ? VideoCodec::kH264 : VideoCodec::kAv1;
    const auto& vi = spec.video_info.count(c.key) ? spec.video_info[c.key] : nlohmann::json::object();
    if (vi.contains("video.crf") && vi["video.crf"].is_number_integer()) spec.video.crf = vi["video.crf"];
    if (vi.contains("video.g") && vi["video.g"].is_number_integer()) spec.video.gop = vi["video.g"];
    if (vi.contains("video.preset") && vi["video.preset"].is_number_integer())
      spec.video.preset = vi["video.preset"];
  }
  spec.tasks = ds.tasks();
  for (std::int64_t i = 0; i < ds.num_episodes(); ++i) {
    if (ds.episode_index_at(i) != i) {
      throw UserError(ds.root().string() + ": episode_index gap: expected episode " + std::to_string(i) +
                      ", found " + std::to_string(ds.episode_index_at(i)) +
                      " (convert keeps indices 0..N-1)");
    }
  }
  return spec;
}

EpisodeInput carried_episode(const LeRobotDataset& ds, std::int64_t e, const DatasetSpec& spec,
                             std::map<std::string, std::vector<double>> values,
                             const std::vector<std::int64_t>& task_map, bool renumbered) {
  const EpisodeMeta& meta = ds.episode(e);
  auto cols = ds.read_columns(e);
  EpisodeInput in;
  in.length = meta.length;
  in.values = std::move(values);
  for (const auto& f : spec.features) {
    if (!in.values.count(f.name)) in.values[f.name] = cols.at(f.name).values;
  }
  in.timestamp = cols.at("timestamp").values;
  in.task_index = cols.at("task_index").values;
  in.tasks = meta.tasks;
  if (in.tasks.empty()) {
    const auto ti = static_cast<std::size_t>(in.task_index.empty() ? 0 : in.task_index.front());
    if (ti >= ds.tasks().size())
      throw UserError(ds.root().string() + ": episode " + std::to_string(e) + " has no task");
    in.tasks = {ds.tasks()[ti]};
  }
  for (double& t : in.task_index) {
    if (!(t >= 0) || t >= static_cast<double>(ds.tasks().size())) {
      throw UserError(ds.root().string() + ": episode " + std::to_string(e) + ": task_index " +
                      std::to_string(t) + " is not in the tasks table");
    }
    if (!task_map.empty()) t = static_cast<double>(task_map[static_cast<std::size_t>(t)]);
  }
  in.stats = ds.episode_stats(e);
  if (in.stats.is_object()) {
    if (renumbered) {
      in.stats.erase("episode_index");
      in.stats.erase("index");
    }
    if (!task_map.empty()) in.stats.erase("task_index");
  }
  return in;
}

bool copyable_as_one_stream(const std::vector<std::pair<std::string, LeRobotDataset::VideoLocation>>& windows,
                            std::string& why) {
  const std::pair<std::string, LeRobotDataset::VideoLocation>* first = nullptr;
  for (const auto& w : windows) {
    const auto& loc = w.second;
    if (!can_copy_segment(loc.file, loc.from_s, loc.to_s, &why)) {
      why = w.first + ": " + why;
      return false;
    }
    if (!first) {
      first = &w;
    } else if (loc.file != first->second.file && !same_codec_parameters(first->second.file, loc.file)) {
      why = w.first + ": codec parameters differ from " + first->first + "'s";
      return false;
    }
  }
  return true;
}

VideoSegment episode_segment(const LeRobotDataset::VideoLocation& loc, const std::string& label,
                             const std::function<void(const std::string&)>& log) {
  VideoSegment seg{loc.file, loc.from_s, loc.to_s, false};
  std::string why;
  seg.copy = can_copy_segment(loc.file, loc.from_s, loc.to_s, &why);
  if (!seg.copy && log) log("re-encoding " + label + " (" + why + ")");
  return seg;
}

std::map<std::string, fs::path> extra_meta_files(const fs::path& root) {
  std::map<std::string, fs::path> out;
  const fs::path meta_dir = root / "meta";
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(meta_dir, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (!it->is_regular_file()) continue;
    const std::string rel = fs::relative(it->path(), meta_dir).generic_string();
    if (!is_format_meta(rel)) out[rel] = it->path();
  }
  return out;
}

namespace {
// True when j is {"episodes": [{"episode_index": 0, ...}, ..., {"episode_index": n-1, ...}], ...}.
bool has_episode_layout(const nlohmann::json& j, std::int64_t n) {
  if (!j.is_object() || !j.contains("episodes") || !j["episodes"].is_array()) return false;
  const auto& e = j["episodes"];
  if (static_cast<std::int64_t>(e.size()) != n) return false;
  for (std::int64_t i = 0; i < n; ++i) {
    const auto& x = e[static_cast<std::size_t>(i)];
    if (!x.is_object() || !x.contains("episode_index") || !x["episode_index"].is_number_integer() ||
        x["episode_index"].get<std::int64_t>() != i)
      return false;
  }
  return true;
}
}  // namespace

std::optional<nlohmann::json> slice_episode_meta(const nlohmann::json& j, std::int64_t episodes,
                                                 std::int64_t begin, std::int64_t end) {
  if (!has_episode_layout(j, episodes)) return std::nullopt;
  nlohmann::json out = j;
  out["episodes"] = nlohmann::json::array();
  for (std::int64_t i = begin; i < end; ++i) {
    nlohmann::json e = j["episodes"][static_cast<std::size_t>(i)];
    e["episode_index"] = i - begin;
    out["episodes"].push_back(std::move(e));
  }
  return out;
}

std::optional<nlohmann::json> concat_episode_meta(const std::vector<nlohmann::json>& parts,
                                                  const std::vector<std::int64_t>& counts) {
  if (parts.empty() || parts.size() != counts.size()) return std::nullopt;
  // The keys besides "episodes" and an integer-valued "summary" must agree.
  auto rest_of = [](const nlohmann::json& j) {
    nlohmann::json r = j;
    r.erase("episodes");
    if (r.contains("summary") && r["summary"].is_object() &&
        std::all_of(r["summary"].begin(), r["summary"].end(),
                    [](const nlohmann::json& v) { return v.is_number_integer(); }))
      r.erase("summary");
    return r;
  };
  if (!parts.front().is_object()) return std::nullopt;
  const nlohmann::json rest = rest_of(parts.front());
  nlohmann::json out = parts.front();
  out["episodes"] = nlohmann::json::array();
  const bool summed = !rest.contains("summary") && out.contains("summary");
  if (summed) {
    for (auto& v : out["summary"]) v = 0;
  }
  std::int64_t offset = 0;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    if (!has_episode_layout(parts[k], counts[k])) return std::nullopt;
    if (rest_of(parts[k]) != rest) return std::nullopt;
    if (summed) {
      for (const auto& [key, v] : parts[k]["summary"].items()) {
        out["summary"][key] = out["summary"].value(key, std::int64_t{0}) + v.get<std::int64_t>();
      }
    }
    for (nlohmann::json e : parts[k]["episodes"]) {
      e["episode_index"] = e["episode_index"].get<std::int64_t>() + offset;
      out["episodes"].push_back(std::move(e));
    }
    offset += counts[k];
  }
  return out;
}

}  // namespace gp::io::detail
