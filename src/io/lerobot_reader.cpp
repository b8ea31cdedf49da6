#include <algorithm>
#include <cmath>
#include <set>
#include <system_error>

#include "core/error.h"
#include "core/json_file.h"
#include "io/lerobot.h"
#include "io/lerobot_meta.h"
#include "io/parquet_util.h"

namespace gp::io {
namespace fs = std::filesystem;
using detail::FeatureInfo;

namespace {

struct VideoLoc {
  fs::path path;
  double from_s = 0.0;
  double to_s = 0.0;  // exclusive end; +inf when unknown (v2.1: the whole file)
};

struct EpisodeLoc {
  fs::path data_path;
  std::int64_t file_first_index = 0;  // global index of the first row of data_path (v3)
  std::map<std::string, VideoLoc> videos;
};

bool version_is(const std::string& v, char major) { return v.size() >= 2 && v[0] == 'v' && v[1] == major; }

std::int64_t row_int(const arrow::Table& t, const std::string& col, std::int64_t row,
                     const std::string& file) {
  auto c = t.GetColumnByName(col);
  if (!c) throw UserError(file + ": column '" + col + "' missing");
  std::vector<double> v;
  detail::append_numeric(*c->Slice(row, 1), 1, file + ": column '" + col + "'", v);
  if (v.size() != 1 || !std::isfinite(v[0]))
    throw UserError(file + ": column '" + col + "' has a null or bad value");
  return static_cast<std::int64_t>(v[0]);
}

double row_double(const arrow::Table& t, const std::string& col, std::int64_t row, const std::string& file) {
  auto c = t.GetColumnByName(col);
  if (!c) throw UserError(file + ": column '" + col + "' missing");
  std::vector<double> v;
  detail::append_numeric(*c->Slice(row, 1), 1, file + ": column '" + col + "'", v);
  if (v.size() != 1 || !std::isfinite(v[0]))
    throw UserError(file + ": column '" + col + "' has a null or bad value");
  return v[0];
}

class EpisodeVideoReader : public VideoFrameReader {
 public:
  EpisodeVideoReader(const VideoLoc& loc, std::int64_t length, std::int64_t episode_index)
      : episode_index_(episode_index),
        decoder_(loc.path, loc.from_s,
                 std::isfinite(loc.to_s) ? std::optional<double>(loc.to_s) : std::nullopt),
        length_(length) {}
  bool next(ImageRGB8& out) override {
    if (read_ >= length_) return false;
    if (!decoder_.next(out)) {
      throw UserError(decoder_.path().string() + ": video ends after " + std::to_string(read_) + " of the " +
                      std::to_string(length_) + " frames of episode " + std::to_string(episode_index_) +
                      " (truncated or corrupt file?)");
    }
    ++read_;
    return true;
  }
  std::int64_t frames_read() const override { return read_; }

 private:
  std::int64_t episode_index_;
  VideoDecoder decoder_;
  std::int64_t length_;
  std::int64_t read_ = 0;
};

}  // namespace

struct LeRobotDataset::Impl {
  fs::path root;
  nlohmann::json info;
  std::string version;
  int fps = 0;
  std::int64_t total_frames = 0;
  std::vector<FeatureInfo> features;
  std::vector<std::string> tasks;
  std::vector<CameraInfo> cameras;
  std::vector<EpisodeMeta> episodes;  // sorted by episode_index
  std::vector<EpisodeLoc> locs;       // parallel to episodes
  std::vector<nlohmann::json> stats;  // parallel to episodes
  bool check_files = true;
  std::map<std::int64_t, std::size_t> by_index;

  // Checks one feature's stats entry: every array has the feature's shape (info.json's
  // `shape`; cameras [3, 1, 1]; count [1]). `what` names the file and episode.
  void check_stats(const nlohmann::json& entry, const std::string& name, const std::string& what) const {
    const FeatureInfo* f = feature(name);
    if (!f) return;
    if (!entry.is_object()) throw UserError(what + ": stats of '" + name + "' must be an object");
    for (const auto& [k, v] : entry.items()) {
      std::vector<std::int64_t> shape;
      const nlohmann::json* cur = &v;
      while (cur->is_array()) {
        shape.push_back(static_cast<std::int64_t>(cur->size()));
        if (cur->empty()) break;
        cur = &(*cur)[0];
      }
      std::vector<std::int64_t> want;
      if (k == "count")
        want = {1};
      else if (f->is_visual())
        want = {3, 1, 1};
      else
        want = f->shape;
      if (shape != want) {
        auto str = [](const std::vector<std::int64_t>& s) {
          std::string o = "[";
          for (std::size_t i = 0; i < s.size(); ++i) o += (i ? ", " : "") + std::to_string(s[i]);
          return o + "]";
        };
        throw UserError(what + ": stats '" + name + "/" + k + "' has shape " + str(shape) + ", expected " +
                        str(want));
      }
    }
  }

  std::string info_file() const { return (root / "meta/info.json").string(); }

  const FeatureInfo* feature(const std::string& name) const {
    for (const auto& f : features) {
      if (f.name == name) return &f;
    }
    return nullptr;
  }

  std::size_t pos(std::int64_t episode_index) const {
    auto it = by_index.find(episode_index);
    if (it == by_index.end()) {
      throw UserError(root.string() + ": no episode " + std::to_string(episode_index) + " (dataset has " +
                      std::to_string(episodes.size()) + ")");
    }
    return it->second;
  }

  void load_info() {
    const nlohmann::ordered_json ordered = read_json_file<nlohmann::ordered_json>(root / "meta/info.json");
    const std::string file = info_file();
    features = detail::parse_features(ordered, file);
    info = nlohmann::json::parse(ordered.dump());
    auto v = info.find("codebase_version");
    if (v == info.end() || !v->is_string())
      throw UserError(file + ": 'codebase_version' missing or not a string");
    version = v->get<std::string>();
    if (!version_is(version, '3') && !version_is(version, '2')) {
      throw UserError(file + ": unsupported codebase_version '" + version + "' (need v2.x or v3.x)");
    }
    auto f = info.find("fps");
    if (f == info.end() || !f->is_number() || !(f->get<double>() > 0) || f->get<double>() > 10000 ||
        std::abs(f->get<double>() - std::round(f->get<double>())) > 1e-9) {
      throw UserError(file + ": field 'fps' must be a positive integer, got " +
                      (f == info.end() ? "nothing" : f->dump()));
    }
    fps = static_cast<int>(std::lround(f->get<double>()));
    total_frames = detail::get_int(info, "total_frames", file, 0);
    detail::get_int(info, "total_episodes", file, 0);
    for (const char* key : {"data_path"}) {
      auto it = info.find(key);
      if (it == info.end() || !it->is_string())
        throw UserError(file + ": field '" + key + "' missing or not a string");
    }
    for (const auto& feat : features) {
      if (feat.dtype != "video") continue;
      auto vp = info.find("video_path");
      if (vp == info.end() || !vp->is_string())
        throw UserError(file + ": video features but no 'video_path' template");
      CameraInfo cam;
      cam.key = feat.name;
      const auto& spec = info["features"][feat.name];
      if (feat.shape.size() != 3)
        throw UserError(file + ": video feature '" + feat.name + "' needs a 3-D shape");
      // Axis order from `names` (HWC is LeRobot's recorder; CHW appears in openpi's converters).
      int h_axis = 0, w_axis = 1;
      if (spec.contains("names") && spec["names"].is_array() && spec["names"].size() == 3) {
        for (int k = 0; k < 3; ++k) {
          const auto& n = spec["names"][k];
          if (n == "height") h_axis = k;
          if (n == "width") w_axis = k;
        }
      }
      cam.height = static_cast<int>(feat.shape[h_axis]);
      cam.width = static_cast<int>(feat.shape[w_axis]);
      const nlohmann::json* vinfo = nullptr;
      if (spec.contains("info") && spec["info"].is_object())
        vinfo = &spec["info"];
      else if (spec.contains("video_info") && spec["video_info"].is_object())
        vinfo = &spec["video_info"];
      if (vinfo) {
        if (vinfo->contains("video.codec") && (*vinfo)["video.codec"].is_string())
          cam.codec = (*vinfo)["video.codec"];
        if (vinfo->contains("video.height") && (*vinfo)["video.height"].is_number_integer() &&
            vinfo->contains("video.width") && (*vinfo)["video.width"].is_number_integer()) {
          cam.height = (*vinfo)["video.height"].get<int>();
          cam.width = (*vinfo)["video.width"].get<int>();
        }
      }
      cameras.push_back(cam);
    }
  }

  void load_v3() {
    // Tasks: pandas DataFrame indexed by the task string ("__index_level_0__" or "task").
    const fs::path tasks_path = root / "meta/tasks.parquet";
    detail::ParquetFile tf(tasks_path);
    auto tt = tf.read();
    std::string task_col;
    for (const char* name : {"task", "__index_level_0__"}) {
      if (tt->GetColumnByName(name)) {
        task_col = name;
        break;
      }
    }
    if (task_col.empty() || !tt->GetColumnByName("task_index")) {
      throw UserError(tasks_path.string() + ": expected columns 'task' (or pandas index) and 'task_index'");
    }
    auto names = detail::strings_of(*tt->GetColumnByName(task_col), tasks_path.string());
    std::vector<double> idx;
    detail::append_numeric(*tt->GetColumnByName("task_index"), 1, tasks_path.string() + ": task_index", idx);
    tasks.assign(names.size(), "");
    std::set<std::int64_t> seen;
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (!std::isfinite(idx[i]) || idx[i] < 0 || idx[i] >= static_cast<double>(names.size()) ||
          !seen.insert(static_cast<std::int64_t>(idx[i])).second) {
        throw UserError(tasks_path.string() + ": task_index values must be 0..N-1 without repeats");
      }
      tasks[static_cast<std::size_t>(idx[i])] = names[i];
    }

    // Episodes: meta/episodes/chunk-*/file-*.parquet, one row per episode.
    const fs::path ep_dir = root / "meta/episodes";
    std::error_code ec;
    if (!fs::is_directory(ep_dir, ec))
      throw UserError(ep_dir.string() + ": episodes metadata directory missing");
    std::vector<fs::path> files;
    for (auto it = fs::recursive_directory_iterator(ep_dir, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      if (it->is_regular_file() && it->path().extension() == ".parquet") files.push_back(it->path());
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) throw UserError(ep_dir.string() + ": no episode parquet files");
    const std::string data_tmpl = info["data_path"].get<std::string>();
    const std::string video_tmpl =
        info.value("video_path", nlohmann::json()).is_string() ? info["video_path"].get<std::string>() : "";
    std::map<fs::path, std::int64_t> first_index;
    for (const auto& file : files) {
      detail::ParquetFile pf(file);
      std::vector<std::string> cols = {
          "episode_index",   "length", "dataset_from_index", "dataset_to_index", "data/chunk_index",
          "data/file_index", "tasks"};
      for (const auto& cam : cameras) {
        for (const char* s : {"chunk_index", "file_index", "from_timestamp", "to_timestamp"}) {
          cols.push_back("videos/" + cam.key + "/" + s);
        }
      }
      std::vector<std::string> stat_cols;
      for (const auto& field : pf.schema()->fields()) {
        if (field->name().rfind("stats/", 0) == 0) stat_cols.push_back(field->name());
      }
      cols.insert(cols.end(), stat_cols.begin(), stat_cols.end());
      auto t = pf.read(cols);
      const std::string fname = file.string();
      auto task_lists = detail::string_lists_of(*t->GetColumnByName("tasks"), fname + ": column 'tasks'");
      for (std::int64_t r = 0; r < t->num_rows(); ++r) {
        EpisodeMeta ep;
        ep.episode_index = row_int(*t, "episode_index", r, fname);
        ep.length = row_int(*t, "length", r, fname);
        ep.dataset_from_index = row_int(*t, "dataset_from_index", r, fname);
        const std::int64_t to = row_int(*t, "dataset_to_index", r, fname);
        if (ep.length < 0 || to - ep.dataset_from_index != ep.length || ep.dataset_from_index < 0) {
          throw UserError(fname + ": episode " + std::to_string(ep.episode_index) +
                          ": length disagrees with dataset_from_index/dataset_to_index");
        }
        ep.tasks = task_lists[r];
        EpisodeLoc loc;
        loc.data_path =
            root / detail::format_template(data_tmpl,
                                           {{"chunk_index", row_int(*t, "data/chunk_index", r, fname)},
                                            {"file_index", row_int(*t, "data/file_index", r, fname)}},
                                           info_file() + ": data_path");
        for (const auto& cam : cameras) {
          const std::string p = "videos/" + cam.key + "/";
          VideoLoc v;
          v.path = root / detail::format_template(video_tmpl,
                                                  {{"video_key", cam.key},
                                                   {"chunk_index", row_int(*t, p + "chunk_index", r, fname)},
                                                   {"file_index", row_int(*t, p + "file_index", r, fname)}},
                                                  info_file() + ": video_path");
          v.from_s = row_double(*t, p + "from_timestamp", r, fname);
          v.to_s = row_double(*t, p + "to_timestamp", r, fname);
          if (v.from_s < 0 || v.to_s < v.from_s) {
            throw UserError(fname + ": episode " + std::to_string(ep.episode_index) + ": bad " + p +
                            "timestamps");
          }
          loc.videos[cam.key] = v;
        }
        nlohmann::json st = nlohmann::json::object();
        for (const auto& c : stat_cols) {
          const std::size_t slash = c.rfind('/');
          if (slash <= 6) continue;
          st[c.substr(6, slash - 6)][c.substr(slash + 1)] =
              detail::json_of(*t->GetColumnByName(c), r, fname + ": column '" + c + "'");
        }
        // v3.0 stats are checked against info.json where they are used (info's checks, export's
        // stats patching); a disagreement then names the data column, which is the likelier culprit.
        stats.push_back(std::move(st));
        auto [fit, inserted] = first_index.emplace(loc.data_path, ep.dataset_from_index);
        if (!inserted) fit->second = std::min(fit->second, ep.dataset_from_index);
        if (by_index.count(ep.episode_index)) {
          throw UserError(fname + ": episode " + std::to_string(ep.episode_index) + " listed twice");
        }
        by_index[ep.episode_index] = episodes.size();
        episodes.push_back(std::move(ep));
        locs.push_back(std::move(loc));
      }
    }
    for (auto& loc : locs) loc.file_first_index = first_index[loc.data_path];
    std::vector<std::size_t> order(episodes.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return episodes[a].episode_index < episodes[b].episode_index;
    });
    std::vector<EpisodeMeta> sorted_eps;
    std::vector<EpisodeLoc> sorted_locs;
    std::vector<nlohmann::json> sorted_stats;
    by_index.clear();
    for (std::size_t i : order) {
      by_index[episodes[i].episode_index] = sorted_eps.size();
      sorted_eps.push_back(std::move(episodes[i]));
      sorted_locs.push_back(std::move(locs[i]));
      sorted_stats.push_back(std::move(stats[i]));
    }
    episodes = std::move(sorted_eps);
    locs = std::move(sorted_locs);
    stats = std::move(sorted_stats);
  }

  void load_v2() {
    const fs::path tasks_path = root / "meta/tasks.jsonl";
    auto task_rows = read_jsonl_file(tasks_path);
    tasks.assign(task_rows.size(), "");
    for (const auto& row : task_rows) {
      const std::int64_t i = detail::get_int(row, "task_index", tasks_path.string(), 0);
      if (i >= static_cast<std::int64_t>(tasks.size()) || !row.contains("task") || !row["task"].is_string()) {
        throw UserError(tasks_path.string() + ": bad row " + row.dump());
      }
      tasks[i] = row["task"].get<std::string>();
    }
    const fs::path ep_path = root / "meta/episodes.jsonl";
    auto rows = read_jsonl_file(ep_path);
    const std::string file = ep_path.string();
    const std::int64_t chunks_size =
        info.contains("chunks_size") ? detail::get_int(info, "chunks_size", info_file(), 1) : 1000;
    const std::string data_tmpl = info["data_path"].get<std::string>();
    const std::string video_tmpl =
        info.value("video_path", nlohmann::json()).is_string() ? info["video_path"].get<std::string>() : "";
    std::vector<std::pair<std::int64_t, nlohmann::json>> sorted;
    for (const auto& row : rows) sorted.emplace_back(detail::get_int(row, "episode_index", file, 0), row);
    std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (std::size_t i = 0; i < sorted.size(); ++i) {
      if (sorted[i].first != static_cast<std::int64_t>(i)) {
        if (i > 0 && sorted[i].first == sorted[i - 1].first) {
          throw UserError(file + ": episode " + std::to_string(sorted[i].first) + " listed twice");
        }
        throw UserError(file + ": episode_index gap: expected episode " + std::to_string(i) + ", found " +
                        std::to_string(sorted[i].first) + " (v2.1 episodes are numbered 0..N-1)");
      }
    }
    if (static_cast<std::int64_t>(sorted.size()) != detail::get_int(info, "total_episodes", info_file(), 0)) {
      throw UserError(file + ": lists " + std::to_string(sorted.size()) +
                      " episodes but meta/info.json total_episodes is " +
                      std::to_string(detail::get_int(info, "total_episodes", info_file(), 0)));
    }
    std::int64_t running = 0;
    for (const auto& [index, row] : sorted) {
      EpisodeMeta ep;
      ep.episode_index = index;
      ep.length = detail::get_int(row, "length", file, 0);
      ep.dataset_from_index = running;
      running += ep.length;
      if (row.contains("tasks") && row["tasks"].is_array()) {
        for (const auto& t : row["tasks"]) {
          if (t.is_string()) ep.tasks.push_back(t.get<std::string>());
        }
      }
      const std::int64_t chunk = index / chunks_size;
      EpisodeLoc loc;
      loc.data_path =
          root / detail::format_template(data_tmpl, {{"episode_chunk", chunk}, {"episode_index", index}},
                                         info_file() + ": data_path");
      for (const auto& cam : cameras) {
        VideoLoc v;
        v.path = root / detail::format_template(
                            video_tmpl,
                            {{"episode_chunk", chunk}, {"video_key", cam.key}, {"episode_index", index}},
                            info_file() + ": video_path");
        v.from_s = 0.0;
        v.to_s = std::numeric_limits<double>::infinity();
        loc.videos[cam.key] = v;
      }
      std::error_code ec;
      if (check_files && !fs::is_regular_file(loc.data_path, ec)) {
        throw UserError(loc.data_path.string() + ": data file of episode " + std::to_string(index) +
                        " missing");
      }
      for (const auto& [key, v] : loc.videos) {
        if (check_files && !fs::is_regular_file(v.path, ec)) {
          throw UserError(v.path.string() + ": video file of episode " + std::to_string(index) +
                          ", camera '" + key + "' missing");
        }
      }
      if (by_index.count(index))
        throw UserError(file + ": episode " + std::to_string(index) + " listed twice");
      by_index[index] = episodes.size();
      episodes.push_back(std::move(ep));
      locs.push_back(std::move(loc));
      stats.push_back(nlohmann::json::object());
    }
    if (running != total_frames) {
      throw UserError(file + ": episode lengths sum to " + std::to_string(running) +
                      " but meta/info.json total_frames is " + std::to_string(total_frames));
    }
    const fs::path stats_path = root / "meta/episodes_stats.jsonl";
    std::error_code ec;
    if (fs::exists(stats_path, ec)) {
      const std::string sfile = stats_path.string();
      int line = 0;
      for (const auto& row : read_jsonl_file(stats_path)) {
        ++line;
        const std::string where = sfile + ": line " + std::to_string(line);
        const std::int64_t index = detail::get_int(row, "episode_index", where, 0);
        auto it = by_index.find(index);
        if (it == by_index.end())
          throw UserError(where + ": episode_index " + std::to_string(index) +
                          " is not in meta/episodes.jsonl");
        if (!row.contains("stats") || !row["stats"].is_object())
          throw UserError(where + ": field 'stats' missing or not an object");
        for (const auto& [name, entry] : row["stats"].items()) {
          check_stats(entry, name, where + " (episode " + std::to_string(index) + ")");
        }
        stats[it->second] = row["stats"];
      }
    }
  }

  // Rows of one episode from its data file, restricted to `columns` (all when empty).
  std::shared_ptr<arrow::Table> episode_table(std::size_t p, const std::vector<std::string>& columns) const {
    const EpisodeMeta& ep = episodes[p];
    const EpisodeLoc& loc = locs[p];
    detail::ParquetFile pf(loc.data_path);
    const std::string fname = loc.data_path.string();
    if (!version_is(version, '3')) {
      auto t = pf.read(columns);
      if (t->num_rows() != ep.length) {
        throw UserError(fname + ": has " + std::to_string(t->num_rows()) +
                        " rows but meta/episodes.jsonl says " + std::to_string(ep.length));
      }
      return t;
    }
    const std::int64_t begin = ep.dataset_from_index - loc.file_first_index;
    const std::int64_t end = begin + ep.length;
    std::vector<int> groups;
    std::int64_t row = 0, first_group_row = -1;
    for (int g = 0; g < pf.num_row_groups(); ++g) {
      const std::int64_t n = pf.row_group_rows(g);
      if (row < end && row + n > begin) {
        if (first_group_row < 0) first_group_row = row;
        groups.push_back(g);
      }
      row += n;
    }
    if (row < end || groups.empty()) {
      throw UserError(fname + ": has " + std::to_string(row) + " rows, fewer than episode " +
                      std::to_string(ep.episode_index) + " needs (rows " + std::to_string(begin) + ".." +
                      std::to_string(end) + ")");
    }
    auto t = pf.read(columns, groups);
    return t->Slice(begin - first_group_row, ep.length);
  }
};

LeRobotDataset::LeRobotDataset(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LeRobotDataset::~LeRobotDataset() = default;
LeRobotDataset::LeRobotDataset(LeRobotDataset&&) noexcept = default;
LeRobotDataset& LeRobotDataset::operator=(LeRobotDataset&&) noexcept = default;

LeRobotDataset LeRobotDataset::open(const fs::path& root, bool check_files) {
  auto impl = std::make_unique<Impl>();
  impl->check_files = check_files;
  impl->root = root;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw UserError(root.string() + ": dataset directory not found");
  try {
    impl->load_info();
    if (version_is(impl->version, '3')) {
      impl->load_v3();
    } else {
      impl->load_v2();
    }
  } catch (const nlohmann::json::exception& e) {
    throw UserError(root.string() + ": bad metadata: " + e.what());
  }
  return LeRobotDataset(std::move(impl));
}

const fs::path& LeRobotDataset::root() const { return impl_->root; }
const std::string& LeRobotDataset::codebase_version() const { return impl_->version; }
int LeRobotDataset::fps() const { return impl_->fps; }
std::int64_t LeRobotDataset::total_frames() const { return impl_->total_frames; }
const nlohmann::json& LeRobotDataset::info() const { return impl_->info; }
const nlohmann::json& LeRobotDataset::features() const { return impl_->info["features"]; }
const std::vector<std::string>& LeRobotDataset::tasks() const { return impl_->tasks; }
const std::vector<CameraInfo>& LeRobotDataset::cameras() const { return impl_->cameras; }
bool LeRobotDataset::has_feature(const std::string& name) const { return impl_->feature(name) != nullptr; }
std::int64_t LeRobotDataset::num_episodes() const {
  return static_cast<std::int64_t>(impl_->episodes.size());
}
std::int64_t LeRobotDataset::episode_index_at(std::int64_t i) const {
  if (i < 0 || i >= num_episodes()) throw UserError(impl_->root.string() + ": episode position out of range");
  return impl_->episodes[static_cast<std::size_t>(i)].episode_index;
}
const EpisodeMeta& LeRobotDataset::episode(std::int64_t episode_index) const {
  return impl_->episodes[impl_->pos(episode_index)];
}

LeRobotDataset::VideoLocation LeRobotDataset::video_location(std::int64_t episode_index,
                                                             const std::string& camera) const {
  const std::size_t p = impl_->pos(episode_index);
  auto it = impl_->locs[p].videos.find(camera);
  if (it == impl_->locs[p].videos.end())
    throw UserError(impl_->info_file() + ": no video feature '" + camera + "'");
  return {it->second.path, it->second.from_s, it->second.to_s};
}

const nlohmann::json& LeRobotDataset::episode_stats(std::int64_t episode_index) const {
  return impl_->stats[impl_->pos(episode_index)];
}

std::map<std::string, Column> LeRobotDataset::read_columns(std::int64_t episode_index) const {
  const std::size_t p = impl_->pos(episode_index);
  auto table = impl_->episode_table(p, {});
  const std::string fname = impl_->locs[p].data_path.string();
  std::map<std::string, Column> out;
  for (const auto& f : impl_->features) {
    if (!f.is_numeric()) continue;
    auto col = table->GetColumnByName(f.name);
    if (!col) throw UserError(fname + ": column '" + f.name + "' declared in meta/info.json is missing");
    Column c;
    c.dtype = f.dtype;
    c.dim = f.size;
    c.values.reserve(static_cast<std::size_t>(table->num_rows() * f.size));
    detail::append_numeric(*col, f.size, fname + ": column '" + f.name + "'", c.values);
    out.emplace(f.name, std::move(c));
  }
  auto idx = out.find("index");
  if (idx != out.end() && !idx->second.values.empty() &&
      idx->second.values.front() != static_cast<double>(impl_->episodes[p].dataset_from_index)) {
    throw UserError(fname + ": rows of episode " + std::to_string(episode_index) +
                    " do not start at dataset_from_index " +
                    std::to_string(impl_->episodes[p].dataset_from_index));
  }
  return out;
}

Column LeRobotDataset::read_column(std::int64_t episode_index, const std::string& name) const {
  const std::size_t p = impl_->pos(episode_index);
  const FeatureInfo* f = impl_->feature(name);
  if (!f || !f->is_numeric()) {
    throw UserError(impl_->info_file() + ": no numeric feature '" + name + "'");
  }
  const std::string fname = impl_->locs[p].data_path.string();
  auto table = impl_->episode_table(p, {name});
  Column c;
  c.dtype = f->dtype;
  c.dim = f->size;
  detail::append_numeric(*table->GetColumnByName(name), f->size, fname + ": column '" + name + "'", c.values);
  return c;
}

std::unique_ptr<VideoFrameReader> LeRobotDataset::open_video(std::int64_t episode_index,
                                                             const std::string& camera) const {
  const std::size_t p = impl_->pos(episode_index);
  auto it = impl_->locs[p].videos.find(camera);
  if (it == impl_->locs[p].videos.end())
    throw UserError(impl_->info_file() + ": no video feature '" + camera + "'");
  return std::make_unique<EpisodeVideoReader>(it->second, impl_->episodes[p].length, episode_index);
}

ImageRGB8 LeRobotDataset::read_frame(std::int64_t episode_index, const std::string& camera,
                                     std::int64_t frame_index, double tolerance_s) const {
  const std::size_t p = impl_->pos(episode_index);
  auto it = impl_->locs[p].videos.find(camera);
  if (it == impl_->locs[p].videos.end())
    throw UserError(impl_->info_file() + ": no video feature '" + camera + "'");
  const EpisodeMeta& ep = impl_->episodes[p];
  if (frame_index < 0 || frame_index >= ep.length) {
    throw UserError("episode " + std::to_string(episode_index) + ": frame " + std::to_string(frame_index) +
                    " out of range [0, " + std::to_string(ep.length) + ")");
  }
  double ts = static_cast<double>(frame_index) / impl_->fps;
  if (has_feature("timestamp")) ts = read_column(episode_index, "timestamp").at(frame_index);
  const double query = it->second.from_s + ts;
  VideoDecoder dec(it->second.path, query);
  ImageRGB8 img, best;
  double best_dist = std::numeric_limits<double>::infinity(), best_pts = 0;
  while (dec.next(img)) {
    const double d = std::abs(dec.pts_s() - query);
    if (d < best_dist) {
      best_dist = d;
      best_pts = dec.pts_s();
      std::swap(best, img);
    }
    if (dec.pts_s() > query + tolerance_s) break;
  }
  if (!(best_dist <= tolerance_s)) {
    throw UserError(it->second.path.string() + ": no frame within tolerance " + std::to_string(tolerance_s) +
                    " s of query timestamp " + std::to_string(query) + " s (episode " +
                    std::to_string(episode_index) + ", frame " + std::to_string(frame_index) +
                    "; nearest decoded pts " +
                    (std::isfinite(best_dist) ? std::to_string(best_pts) : std::string("none")) + ")");
  }
  return best;
}

}  // namespace gp::io
