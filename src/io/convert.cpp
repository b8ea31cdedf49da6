#include "io/convert.h"

#include <signal.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <set>
#include <system_error>

#include "core/error.h"
#include "io/lerobot.h"
#include "io/video.h"

namespace gp::io {
namespace fs = std::filesystem;

namespace {

const std::set<std::string> kDefaultColumns = {"timestamp", "frame_index", "episode_index", "index", "task_index"};

// Files under meta/ that belong to the format and are rewritten, not copied.
bool is_format_meta(const std::string& rel) {
  static const std::set<std::string> kFiles = {"info.json",     "stats.json",          "tasks.parquet",
                                               "tasks.jsonl",   "episodes.jsonl",      "episodes_stats.jsonl"};
  return kFiles.count(rel) || rel.rfind("episodes/", 0) == 0;
}

// Removes `.<name>.tmp-<pid>-...` directories beside `out` whose process is gone.
std::int64_t remove_stale_temporaries(const fs::path& out, const std::function<void(const std::string&)>& log) {
  const fs::path parent = out.has_parent_path() ? out.parent_path() : fs::path(".");
  // Appended piecewise: `"." + string + ".tmp-"` trips GCC 12's false -Wrestrict (bug 105329).
  std::string prefix = ".";
  prefix += out.filename().string();
  prefix += ".tmp-";
  std::error_code ec;
  std::int64_t removed = 0;
  if (!fs::is_directory(parent, ec)) return 0;
  for (const auto& e : fs::directory_iterator(parent, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    long pid = 0;
    try {
      pid = std::stol(name.substr(prefix.size()));
    } catch (const std::exception&) {
      continue;
    }
    if (pid <= 0 || (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH)) {
      fs::remove_all(e.path(), ec);
      if (log) log("removed the temporary directory of an interrupted run: " + e.path().string());
      ++removed;
    }
  }
  return removed;
}

}  // namespace

ConvertSummary convert_dataset(const ConvertOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string to = parse_codebase_version(o.to);
  std::error_code ec;
  if (fs::exists(o.out, ec)) throw UserError(o.out.string() + ": already exists; not overwritten");
  const LeRobotDataset ds = LeRobotDataset::open(o.in);
  if (fs::weakly_canonical(o.in, ec) == fs::weakly_canonical(o.out, ec)) throw UserError("--out must differ from --in");
  ConvertSummary summary;
  summary.from = ds.codebase_version();
  const std::string info_file = (o.in / "meta/info.json").string();

  DatasetSpec spec;
  spec.codebase_version = to;
  spec.fps = ds.fps();
  spec.robot_type = ds.info().value("robot_type", nlohmann::json()).is_string() ? ds.info()["robot_type"].get<std::string>() : "";
  for (const auto& [name, f] : ds.features().items()) {
    const std::string dtype = f.value("dtype", "");
    if (dtype == "video" || kDefaultColumns.count(name)) continue;
    if (dtype == "image" || dtype == "string") {
      throw UserError(info_file + ": feature '" + name + "' has dtype '" + dtype + "', which convert does not carry");
    }
    if (dtype != "float32" && dtype != "float64" && dtype != "int64" && dtype != "bool") {
      throw UserError(info_file + ": feature '" + name + "' has dtype '" + dtype +
                      "'; convert writes float32, float64, int64 and bool features");
    }
    const auto& shape = f.at("shape");
    if (!shape.is_array() || shape.size() != 1) {
      throw UserError(info_file + ": feature '" + name + "' has shape " + shape.dump() + "; convert needs 1-D shapes");
    }
    spec.features.push_back({name, dtype, shape[0].get<std::int64_t>(), f.value("names", nlohmann::json())});
  }
  for (const auto& x : o.extra_features) {
    if (ds.has_feature(x.spec.name)) {
      throw UserError(info_file + ": feature '" + x.spec.name + "' already exists; not added again");
    }
    spec.features.push_back(x.spec);
  }
  for (const char* d : {"timestamp", "frame_index", "episode_index", "index", "task_index"}) {
    if (!ds.has_feature(d)) throw UserError(info_file + ": default column '" + std::string(d) + "' missing");
  }
  for (const auto& c : ds.cameras()) {
    spec.cameras.push_back({c.key, c.width, c.height, c.codec});
    const auto& finfo = ds.features()[c.key];
    if (finfo.contains("info") && finfo["info"].is_object()) spec.video_info[c.key] = finfo["info"];
  }
  for (const auto& k : o.omit_videos) {
    if (!spec.video_info.count(k)) spec.video_info[k] = nlohmann::json::object();
  }
  spec.omit_videos = o.omit_videos;
  // Re-encoding settings from the first camera's recorded encoder settings.
  if (!ds.cameras().empty()) {
    const auto& c = ds.cameras().front();
    spec.video.codec = c.codec == "h264" ? VideoCodec::kH264 : VideoCodec::kAv1;
    const auto& vi = spec.video_info.count(c.key) ? spec.video_info[c.key] : nlohmann::json::object();
    if (vi.contains("video.crf") && vi["video.crf"].is_number_integer()) spec.video.crf = vi["video.crf"];
    if (vi.contains("video.g") && vi["video.g"].is_number_integer()) spec.video.gop = vi["video.g"];
    if (vi.contains("video.preset") && vi["video.preset"].is_number_integer()) spec.video.preset = vi["video.preset"];
  }
  spec.tasks = ds.tasks();
  for (std::int64_t i = 0; i < ds.num_episodes(); ++i) {
    if (ds.episode_index_at(i) != i) {
      throw UserError(o.in.string() + ": episode_index gap: expected episode " + std::to_string(i) + ", found " +
                      std::to_string(ds.episode_index_at(i)) + " (convert keeps indices 0..N-1)");
    }
  }

  // Copy or re-encode, per camera (v3.0 target) or per episode and camera (v2.1 target).
  auto omitted = [&](const std::string& key) {
    return std::find(o.omit_videos.begin(), o.omit_videos.end(), key) != o.omit_videos.end();
  };
  std::map<std::string, bool> copy_camera;
  if (to == "v3.0") {
    for (const auto& c : ds.cameras()) {
      if (omitted(c.key)) continue;
      bool copy = true;
      std::string why;
      fs::path first;
      for (std::int64_t e = 0; e < ds.num_episodes() && copy; ++e) {
        const auto loc = ds.video_location(e, c.key);
        if (!can_copy_segment(loc.file, loc.from_s, loc.to_s, &why)) {
          why = "episode " + std::to_string(e) + ": " + why;
          copy = false;
        } else if (first.empty()) {
          first = loc.file;
        } else if (loc.file != first && !same_codec_parameters(first, loc.file)) {
          why = "episode " + std::to_string(e) + ": codec parameters differ from episode 0's";
          copy = false;
        }
      }
      copy_camera[c.key] = copy;
      if (!copy && o.log) o.log("re-encoding every episode of " + c.key + " (" + why + ")");
    }
  }

  const std::int64_t stale = remove_stale_temporaries(o.out, o.log);
  summary.stale_removed = stale;
  LeRobotWriter writer(o.out, spec);
  for (std::int64_t e = 0; e < ds.num_episodes(); ++e) {
    const EpisodeMeta& meta = ds.episode(e);
    auto cols = ds.read_columns(e);
    EpisodeInput in;
    in.length = meta.length;
    for (const auto& x : o.extra_features) in.values[x.spec.name] = x.compute(cols, meta.length);
    for (const auto& f : spec.features) {
      if (!in.values.count(f.name)) in.values[f.name] = cols.at(f.name).values;
    }
    in.timestamp = cols.at("timestamp").values;
    in.task_index = cols.at("task_index").values;
    in.tasks = meta.tasks;
    if (in.tasks.empty()) {
      const auto ti = static_cast<std::size_t>(in.task_index.empty() ? 0 : in.task_index.front());
      if (ti >= ds.tasks().size()) throw UserError(o.in.string() + ": episode " + std::to_string(e) + " has no task");
      in.tasks = {ds.tasks()[ti]};
    }
    for (double t : in.task_index) {
      if (!(t >= 0) || t >= static_cast<double>(ds.tasks().size())) {
        throw UserError(o.in.string() + ": episode " + std::to_string(e) + ": task_index " + std::to_string(t) +
                        " is not in the tasks table");
      }
    }
    in.stats = ds.episode_stats(e);
    for (const auto& c : ds.cameras()) {
      if (omitted(c.key)) continue;
      const auto loc = ds.video_location(e, c.key);
      VideoSegment seg{loc.file, loc.from_s, loc.to_s, false};
      if (to == "v3.0") {
        seg.copy = copy_camera[c.key];
      } else {
        std::string why;
        seg.copy = can_copy_segment(loc.file, loc.from_s, loc.to_s, &why);
        if (!seg.copy && o.log) o.log("re-encoding episode " + std::to_string(e) + " of " + c.key + " (" + why + ")");
      }
      in.videos[c.key] = seg;
    }
    const auto reencoded = writer.add_episode(in);
    summary.videos_reencoded += static_cast<std::int64_t>(reencoded.size());
    summary.videos_copied += static_cast<std::int64_t>(in.videos.size() - reencoded.size());
    summary.frames += meta.length;
    ++summary.episodes;
  }
  const fs::path meta_dir = o.in / "meta";
  for (auto it = fs::recursive_directory_iterator(meta_dir, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (!it->is_regular_file()) continue;
    const std::string rel = fs::relative(it->path(), meta_dir).generic_string();
    if (is_format_meta(rel)) continue;
    writer.add_meta_copy(rel, it->path());
  }
  writer.finalize();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace gp::io
