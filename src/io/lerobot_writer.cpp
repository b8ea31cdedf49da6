#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numeric>
#include <set>
#include <system_error>

#include "core/error.h"
#include "core/json_file.h"
#include "io/image_stats.h"
#include "io/lerobot.h"
#include "io/lerobot_meta.h"
#include "io/parquet_util.h"

namespace gp::io {
namespace fs = std::filesystem;

namespace {

constexpr const char* kDataPath = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet";
constexpr const char* kVideoPath = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4";
constexpr const char* kDataPathV21 = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet";
constexpr const char* kVideoPathV21 =
    "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4";
constexpr std::int64_t kChunksSize = 1000;
const char* kStatKeysV3[] = {"min", "max", "mean", "std", "count", "q01", "q10", "q50", "q90", "q99"};
const char* kStatKeysV21[] = {"min", "max", "mean", "std", "count"};
const double kQuantiles[] = {0.01, 0.10, 0.50, 0.90, 0.99};
const char* kQuantileNames[] = {"q01", "q10", "q50", "q90", "q99"};

std::shared_ptr<arrow::DataType> arrow_type(const std::string& dtype) {
  if (dtype == "float32") return arrow::float32();
  if (dtype == "float64") return arrow::float64();
  if (dtype == "int64") return arrow::int64();
  if (dtype == "bool") return arrow::boolean();
  return nullptr;
}

// Per-episode statistics of one numeric feature: values [n, dim].
struct NumStats {
  std::vector<double> min, max, mean, std;
  std::vector<std::vector<double>> q;  // [5][dim]
  std::int64_t count = 0;
};

NumStats compute_stats(const std::vector<double>& values, std::int64_t dim) {
  NumStats s;
  const std::int64_t n = dim > 0 ? static_cast<std::int64_t>(values.size()) / dim : 0;
  s.count = n;
  s.q.assign(5, std::vector<double>(dim, 0.0));
  std::vector<double> col(n);
  for (std::int64_t k = 0; k < dim; ++k) {
    for (std::int64_t i = 0; i < n; ++i) col[i] = values[i * dim + k];
    std::sort(col.begin(), col.end());
    double sum = std::accumulate(col.begin(), col.end(), 0.0);
    double mean = n ? sum / n : 0.0;
    double var = 0.0;
    for (double v : col) var += (v - mean) * (v - mean);
    s.min.push_back(n ? col.front() : 0.0);
    s.max.push_back(n ? col.back() : 0.0);
    s.mean.push_back(mean);
    s.std.push_back(n ? std::sqrt(var / n) : 0.0);
    for (int qi = 0; qi < 5; ++qi) {
      if (!n) continue;
      const double pos = kQuantiles[qi] * (n - 1);
      const auto lo = static_cast<std::int64_t>(std::floor(pos));
      const std::int64_t hi = std::min<std::int64_t>(lo + 1, n - 1);
      s.q[qi][k] = col[lo] + (col[hi] - col[lo]) * (pos - lo);
    }
  }
  return s;
}

// The numeric statistics of a histogram (values normalised to [0, 1] like LeRobot's).
NumStats histogram_stats(const ImageHistogram& h) {
  NumStats s;
  s.count = h.frames;
  s.q.assign(5, std::vector<double>(3, 0.0));
  for (int c = 0; c < 3; ++c) {
    std::int64_t n = 0;
    double sum = 0, sum2 = 0;
    int lo = 255, hi = 0;
    for (int v = 0; v < 256; ++v) {
      if (!h.bins[c][v]) continue;
      n += h.bins[c][v];
      sum += static_cast<double>(h.bins[c][v]) * v;
      sum2 += static_cast<double>(h.bins[c][v]) * v * v;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    const double mean = n ? sum / n : 0.0;
    s.mean.push_back(mean / 255.0);
    s.std.push_back(n ? std::sqrt(std::max(0.0, sum2 / n - mean * mean)) / 255.0 : 0.0);
    s.min.push_back(n ? lo / 255.0 : 0.0);
    s.max.push_back(n ? hi / 255.0 : 0.0);
    for (int qi = 0; qi < 5 && n; ++qi) {
      const double target = kQuantiles[qi] * (n - 1);
      std::int64_t acc = 0;
      int v = 0;
      for (; v < 255; ++v) {
        acc += h.bins[c][v];
        if (static_cast<double>(acc) > target) break;
      }
      s.q[qi][c] = v / 255.0;
    }
  }
  return s;
}

nlohmann::json stats_json(const NumStats& s, const std::string& dtype, bool image) {
  auto vec = [&](const std::vector<double>& v, bool typed) {
    nlohmann::json a = nlohmann::json::array();
    for (double x : v) {
      if (image)
        a.push_back(nlohmann::json::array({nlohmann::json::array({x})}));
      else if (typed && dtype == "bool")
        a.push_back(x != 0.0);
      else if (typed && dtype == "int64")
        a.push_back(static_cast<std::int64_t>(x));
      else
        a.push_back(x);
    }
    return a;
  };
  nlohmann::json j;
  j["min"] = vec(s.min, true);
  j["max"] = vec(s.max, true);
  j["mean"] = vec(s.mean, false);
  j["std"] = vec(s.std, false);
  j["count"] = nlohmann::json::array({s.count});
  for (int qi = 0; qi < 5; ++qi) j[kQuantileNames[qi]] = vec(s.q[qi], false);
  return j;
}

// A growing list<...> column of the episodes table built from JSON rows.
std::shared_ptr<arrow::DataType> json_list_type(const nlohmann::json& sample, const std::string& dtype,
                                                bool typed) {
  std::shared_ptr<arrow::DataType> leaf = arrow::float64();
  if (typed && dtype == "bool") leaf = arrow::boolean();
  if (typed && dtype == "int64") leaf = arrow::int64();
  std::shared_ptr<arrow::DataType> t = leaf;
  const nlohmann::json* cur = &sample;
  int depth = 0;
  while (cur->is_array() && !cur->empty()) {
    ++depth;
    cur = &(*cur)[0];
  }
  for (int i = 0; i < depth; ++i) t = arrow::list(t);
  return t;
}

void append_json(arrow::ArrayBuilder* b, const nlohmann::json& v) {
  if (v.is_array()) {
    auto* lb = static_cast<arrow::ListBuilder*>(b);
    detail::check(lb->Append(), "episodes table");
    for (const auto& x : v) append_json(lb->value_builder(), x);
    return;
  }
  switch (b->type()->id()) {
    case arrow::Type::BOOL:
      detail::check(static_cast<arrow::BooleanBuilder*>(b)->Append(v.get<bool>()), "episodes table");
      break;
    case arrow::Type::INT64:
      detail::check(static_cast<arrow::Int64Builder*>(b)->Append(v.get<std::int64_t>()), "episodes table");
      break;
    default:
      detail::check(static_cast<arrow::DoubleBuilder*>(b)->Append(v.get<double>()), "episodes table");
  }
}

struct OutColumn {
  std::string name;
  std::shared_ptr<arrow::DataType> type;
  std::vector<nlohmann::json> rows;
};

std::shared_ptr<arrow::Array> build_array(const OutColumn& c) {
  std::unique_ptr<arrow::ArrayBuilder> b;
  detail::check(arrow::MakeBuilder(arrow::default_memory_pool(), c.type, &b), "episodes table");
  for (const auto& r : c.rows) {
    if (c.type->id() == arrow::Type::STRING) {
      detail::check(static_cast<arrow::StringBuilder*>(b.get())->Append(r.get<std::string>()),
                    "episodes table");
    } else if (c.type->id() == arrow::Type::LIST && c.type->field(0)->type()->id() == arrow::Type::STRING) {
      auto* lb = static_cast<arrow::ListBuilder*>(b.get());
      detail::check(lb->Append(), "episodes table");
      for (const auto& s : r) {
        detail::check(static_cast<arrow::StringBuilder*>(lb->value_builder())->Append(s.get<std::string>()),
                      "episodes table");
      }
    } else {
      append_json(b.get(), r);
    }
  }
  std::shared_ptr<arrow::Array> out;
  detail::check(b->Finish(&out), "episodes table");
  return out;
}

// The `huggingface` schema metadata `datasets` writes. v2.1 is read by lerobot 0.3.x with
// datasets <= 3.6, which knows fixed-length vectors as "Sequence" and fails on 4.x's "List".
std::string hf_features_metadata(const std::vector<FeatureSpec>& features, bool v21) {
  nlohmann::json f = nlohmann::json::object();
  for (const auto& s : features) {
    nlohmann::json value = {{"dtype", s.dtype}, {"_type", "Value"}};
    if (s.dim == 1) {
      f[s.name] = value;
    } else {
      f[s.name] = {{"feature", value}, {"length", s.dim}, {"_type", v21 ? "Sequence" : "List"}};
    }
  }
  return nlohmann::json{{"info", {{"features", f}}}}.dump();
}

// A carried stats entry retyped for the output (min/max keep the feature's dtype, count is
// int64, the rest double), or null when it lacks one of `keys`.
nlohmann::json retype_leaf(const nlohmann::json& v, const std::string& dtype, bool typed) {
  if (v.is_array()) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& x : v) a.push_back(retype_leaf(x, dtype, typed));
    return a;
  }
  if (!v.is_boolean() && !v.is_number()) throw UserError("value " + v.dump() + " is not a number");
  const double x = v.is_boolean() ? (v.get<bool>() ? 1.0 : 0.0) : v.get<double>();
  if (typed && dtype == "bool") return x != 0.0;
  if (typed && dtype == "int64") return static_cast<std::int64_t>(std::llround(x));
  return x;
}

// The keys of `keys` that the carried entry all[name] holds, retyped; an empty object when none.
template <std::size_t N>
nlohmann::json carried_keys(const nlohmann::json& all, const std::string& name, const std::string& dtype,
                            const char* const (&keys)[N]) {
  nlohmann::json out = nlohmann::json::object();
  if (!all.is_object() || !all.contains(name) || !all[name].is_object()) return out;
  const nlohmann::json& e = all[name];
  for (const char* k : keys) {
    if (!e.contains(k) || !e[k].is_array()) continue;
    const std::string key = k;
    try {
      out[k] = key == "count" ? retype_leaf(e[k], "int64", true)
                              : retype_leaf(e[k], dtype, key == "min" || key == "max");
    } catch (const UserError& err) {
      throw UserError("stats '" + name + "/" + key + "' of the source: " + err.what());
    }
  }
  return out;
}

// The carried entry when it holds every key of `keys`, else null.
template <std::size_t N>
nlohmann::json carried_stats(const nlohmann::json& all, const std::string& name, const std::string& dtype,
                             const char* const (&keys)[N]) {
  nlohmann::json out = carried_keys(all, name, dtype, keys);
  return out.size() == N ? out : nlohmann::json();
}

// Leaves of a nested numeric JSON array, in order.
void flatten(const nlohmann::json& v, std::vector<double>& out) {
  if (v.is_array()) {
    for (const auto& x : v) flatten(x, out);
  } else {
    out.push_back(v.is_boolean() ? (v.get<bool>() ? 1.0 : 0.0) : v.get<double>());
  }
}
// `shape`'s structure with the leaves replaced by values[pos...].
nlohmann::json unflatten(const nlohmann::json& shape, const std::vector<double>& values, std::size_t& pos) {
  if (!shape.is_array()) return values.at(pos++);
  nlohmann::json a = nlohmann::json::array();
  for (const auto& x : shape) a.push_back(unflatten(x, values, pos));
  return a;
}

// Dataset-wide stats from per-episode entries (weighted means, pooled variance, extreme
// min/max, count-weighted quantiles), as lerobot aggregates them.
nlohmann::json aggregate_stats(const std::vector<nlohmann::json>& entries) {
  nlohmann::json out = nlohmann::json::object();
  if (entries.empty()) return out;
  std::vector<double> counts;
  double total = 0;
  for (const auto& e : entries) {
    counts.push_back(e.at("count").at(0).get<double>());
    total += counts.back();
  }
  auto leaves = [&](std::size_t i, const char* k) {
    std::vector<double> v;
    flatten(entries[i].at(k), v);
    return v;
  };
  const nlohmann::json& shape = entries[0].at("mean");
  const std::size_t n = leaves(0, "mean").size();
  std::vector<double> mean(n, 0.0), var(n, 0.0), mn(n, 1e300), mx(n, -1e300);
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const auto m = leaves(i, "mean");
    const auto lo = leaves(i, "min"), hi = leaves(i, "max");
    for (std::size_t k = 0; k < n; ++k) {
      mean[k] += total > 0 ? m[k] * counts[i] / total : 0.0;
      mn[k] = std::min(mn[k], lo[k]);
      mx[k] = std::max(mx[k], hi[k]);
    }
  }
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const auto m = leaves(i, "mean"), sd = leaves(i, "std");
    for (std::size_t k = 0; k < n; ++k) {
      var[k] += total > 0 ? (sd[k] * sd[k] + (m[k] - mean[k]) * (m[k] - mean[k])) * counts[i] / total : 0.0;
    }
  }
  for (auto& v : var) v = std::sqrt(std::max(0.0, v));
  std::size_t pos = 0;
  out["min"] = unflatten(shape, mn, pos);
  pos = 0;
  out["max"] = unflatten(shape, mx, pos);
  pos = 0;
  out["mean"] = unflatten(shape, mean, pos);
  pos = 0;
  out["std"] = unflatten(shape, var, pos);
  out["count"] = nlohmann::json::array({static_cast<std::int64_t>(total)});
  for (const char* q : {"q01", "q10", "q50", "q90", "q99"}) {
    bool all = true;
    for (const auto& e : entries) all = all && e.contains(q);
    if (!all) continue;
    std::vector<double> acc(n, 0.0);
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const auto v = leaves(i, q);
      for (std::size_t k = 0; k < n; ++k) acc[k] += total > 0 ? v[k] * counts[i] / total : 0.0;
    }
    pos = 0;
    out[q] = unflatten(shape, acc, pos);
  }
  return out;
}

}  // namespace

std::string jsonl_line(const nlohmann::ordered_json& value) { return detail::python_json_line(value); }

std::string parse_codebase_version(const std::string& name) {
  if (name == "v3.0" || name == "v2.1") return name;
  throw UserError("--format must be v3.0 or v2.1, got '" + name + "'");
}

void ImageHistogram::add(ConstImageView img) {
  for (int y = 0; y < img.height; ++y) {
    const std::uint8_t* row = img.data + y * img.stride;
    for (int x = 0; x < img.width; ++x) {
      ++bins[0][row[3 * x]];
      ++bins[1][row[3 * x + 1]];
      ++bins[2][row[3 * x + 2]];
    }
  }
  ++frames;
}

void ImageHistogram::merge(const ImageHistogram& other) {
  for (int c = 0; c < 3; ++c) {
    for (int v = 0; v < 256; ++v) bins[c][v] += other.bins[c][v];
  }
  frames += other.frames;
}

nlohmann::json ImageHistogram::stats_json() const {
  return io::stats_json(histogram_stats(*this), "float32", true);
}

struct LeRobotWriter::Impl {
  fs::path root;
  fs::path tmp;
  DatasetSpec spec;
  bool v21 = false;
  enum class Mode { kNone, kFrames, kEpisodes } mode = Mode::kNone;
  std::vector<FeatureSpec> all_features;  // spec.features + the 5 default columns
  std::shared_ptr<arrow::Schema> schema;
  std::unique_ptr<detail::ParquetStreamWriter> data;              // v3.0: the one data file
  std::vector<std::unique_ptr<VideoEncoder>> encoders;            // per camera (v2.1: this episode's)
  std::vector<std::unique_ptr<VideoPacketWriter>> copiers;        // per camera, v3.0 copied videos
  std::vector<std::string> encoder_names;                         // per camera, once one was opened
  std::vector<ImageHistogram> episode_hist, total_hist;           // per camera
  std::vector<bool> hist_complete;                                // per camera: total_hist covers every frame
  std::vector<std::vector<nlohmann::json>> camera_episode_stats;  // per camera, per episode
  std::map<std::string, std::vector<double>> episode_values, all_values;
  std::vector<double> episode_timestamps;  // add_episode: the source's timestamps
  std::vector<double> episode_task_index;  // add_episode: the source's task_index column
  std::vector<std::string> tasks;
  std::int64_t episode_frames = 0;
  std::int64_t total_frames = 0;
  std::int64_t video_frames_before = 0;      // frames already in each camera's MP4
  std::vector<nlohmann::json> episode_rows;  // v3.0: meta/episodes rows; v2.1: episodes.jsonl lines
  std::vector<nlohmann::json> stats_rows;    // v2.1: episodes_stats.jsonl lines
  std::map<std::string, nlohmann::json> meta_files;
  std::map<std::string, fs::path> meta_copies;
  bool finalized = false;

  const FeatureSpec* feature(const std::string& name) const {
    for (const auto& f : spec.features) {
      if (f.name == name) return &f;
    }
    return nullptr;
  }
  bool omitted(const std::string& key) const {
    return std::find(spec.omit_videos.begin(), spec.omit_videos.end(), key) != spec.omit_videos.end();
  }
  std::int64_t next_episode() const { return static_cast<std::int64_t>(episode_rows.size()); }

  fs::path data_file(std::int64_t episode_index) const {
    if (!v21) return tmp / "data/chunk-000/file-000.parquet";
    return tmp / detail::format_template(
                     kDataPathV21,
                     {{"episode_chunk", episode_index / kChunksSize}, {"episode_index", episode_index}},
                     "data_path");
  }
  fs::path video_file(const std::string& key, std::int64_t episode_index) const {
    if (!v21) return tmp / "videos" / key / "chunk-000/file-000.mp4";
    return tmp / detail::format_template(kVideoPathV21,
                                         {{"episode_chunk", episode_index / kChunksSize},
                                          {"video_key", key},
                                          {"episode_index", episode_index}},
                                         "video_path");
  }
  std::unique_ptr<VideoEncoder> new_encoder(std::size_t cam, std::int64_t episode_index) {
    const fs::path p = video_file(spec.cameras[cam].key, episode_index);
    fs::create_directories(p.parent_path());
    auto e = std::make_unique<VideoEncoder>(p, spec.cameras[cam].width, spec.cameras[cam].height, spec.fps,
                                            spec.video);
    encoder_names[cam] = e->encoder_name();
    return e;
  }

  void write_episode_data(std::int64_t episode_index) {
    const std::int64_t n = episode_frames;
    std::vector<std::shared_ptr<arrow::Array>> arrays;
    for (const auto& f : all_features) {
      const std::vector<double>& v = episode_values[f.name];
      std::unique_ptr<arrow::ArrayBuilder> b;
      auto type = arrow_type(f.dtype);
      auto full = schema->GetFieldByName(f.name)->type();
      detail::check(arrow::MakeBuilder(arrow::default_memory_pool(), full, &b), "data table");
      arrow::ArrayBuilder* vb = b.get();
      if (f.dim != 1) vb = static_cast<arrow::FixedSizeListBuilder*>(b.get())->value_builder();
      for (std::int64_t i = 0; i < n; ++i) {
        if (f.dim != 1)
          detail::check(static_cast<arrow::FixedSizeListBuilder*>(b.get())->Append(), "data table");
        for (std::int64_t k = 0; k < f.dim; ++k) {
          const double x = v[i * f.dim + k];
          arrow::Status st;
          if (f.dtype == "float32")
            st = static_cast<arrow::FloatBuilder*>(vb)->Append(static_cast<float>(x));
          else if (f.dtype == "float64")
            st = static_cast<arrow::DoubleBuilder*>(vb)->Append(x);
          else if (f.dtype == "int64")
            st = static_cast<arrow::Int64Builder*>(vb)->Append(static_cast<std::int64_t>(x));
          else
            st = static_cast<arrow::BooleanBuilder*>(vb)->Append(x != 0.0);
          detail::check(st, "data table");
        }
      }
      std::shared_ptr<arrow::Array> a;
      detail::check(b->Finish(&a), "data table");
      arrays.push_back(a);
    }
    const auto table = arrow::Table::Make(schema, arrays, n);
    if (v21) {
      const fs::path p = data_file(episode_index);
      fs::create_directories(p.parent_path());
      detail::ParquetStreamWriter w(p, schema);
      w.write(*table);
      w.close();
    } else {
      data->write(*table);
    }
  }

  // Closes the current episode: default columns, data rows, stats, metadata rows.
  void finish_episode(const std::vector<std::string>& ep_tasks, const nlohmann::json& carried) {
    const std::string& task = ep_tasks.front();
    auto tit = std::find(tasks.begin(), tasks.end(), task);
    const auto task_index = static_cast<std::int64_t>(tit - tasks.begin());
    if (tit == tasks.end()) tasks.push_back(task);
    for (std::size_t i = 1; i < ep_tasks.size(); ++i) {
      if (std::find(tasks.begin(), tasks.end(), ep_tasks[i]) == tasks.end()) tasks.push_back(ep_tasks[i]);
    }
    const std::int64_t episode_index = next_episode();
    const std::int64_t n = episode_frames;
    for (std::int64_t i = 0; i < n; ++i) {
      const double ts =
          episode_timestamps.empty() ? static_cast<double>(i) / spec.fps : episode_timestamps[i];
      episode_values["timestamp"].push_back(static_cast<double>(static_cast<float>(ts)));
      episode_values["frame_index"].push_back(static_cast<double>(i));
      episode_values["episode_index"].push_back(static_cast<double>(episode_index));
      episode_values["index"].push_back(static_cast<double>(total_frames + i));
      episode_values["task_index"].push_back(episode_task_index.empty() ? static_cast<double>(task_index)
                                                                        : episode_task_index[i]);
    }
    episode_timestamps.clear();
    episode_task_index.clear();
    write_episode_data(episode_index);

    // Per-feature stats of this episode, in the output format's key set.
    nlohmann::json stats = nlohmann::json::object();
    // Carried keys win; missing ones are computed (e.g. quantiles going from v2.1 to v3.0).
    auto fill = [&](nlohmann::json computed, const nlohmann::json& kept) {
      for (const auto& [k, v] : kept.items()) computed[k] = v;
      return computed;
    };
    auto feature_stats = [&](const FeatureSpec& f) {
      nlohmann::json c = v21 ? carried_stats(carried, f.name, f.dtype, kStatKeysV21)
                             : carried_stats(carried, f.name, f.dtype, kStatKeysV3);
      if (!c.is_null()) return c;
      return fill(stats_json(compute_stats(episode_values[f.name], f.dim), f.dtype, false),
                  carried_keys(carried, f.name, f.dtype, kStatKeysV3));
    };
    for (std::size_t k = 0; k < spec.features.size(); ++k)
      stats[spec.features[k].name] = feature_stats(spec.features[k]);
    for (std::size_t i = 0; i < spec.cameras.size(); ++i) {
      const std::string& key = spec.cameras[i].key;
      nlohmann::json c = v21 ? carried_stats(carried, key, "float32", kStatKeysV21)
                             : carried_stats(carried, key, "float32", kStatKeysV3);
      if (c.is_null() && episode_hist[i].frames == 0) {
        if (!omitted(key))
          throw UserError(root.string() + ": episode " + std::to_string(episode_index) +
                          ": no stats for camera '" + key + "'");
        c = ImageHistogram{}.stats_json();
      }
      if (c.is_null()) {
        const nlohmann::json kept = carried_keys(carried, key, "float32", kStatKeysV3);
        c = fill(histogram_stats_json(episode_hist[i]), kept);
        if (kept.empty())
          total_hist[i].merge(episode_hist[i]);
        else
          hist_complete[i] = false;
      } else {
        hist_complete[i] = false;
      }
      episode_hist[i] = ImageHistogram{};
      camera_episode_stats[i].push_back(c);
      stats[key] = c;
    }
    for (std::size_t k = spec.features.size(); k < all_features.size(); ++k) {
      stats[all_features[k].name] = feature_stats(all_features[k]);
    }
    if (v21) {
      for (auto& [name, entry] : stats.items()) {
        for (const char* q : {"q01", "q10", "q50", "q90", "q99"}) entry.erase(q);
      }
    }

    if (v21) {
      nlohmann::ordered_json line = nlohmann::ordered_json::object();
      line["episode_index"] = episode_index;
      line["tasks"] = ep_tasks;
      line["length"] = n;
      episode_rows.push_back(nlohmann::json::parse(line.dump()));
      nlohmann::ordered_json sline = nlohmann::ordered_json::object();
      sline["episode_index"] = episode_index;
      nlohmann::ordered_json ordered_stats = nlohmann::ordered_json::object();
      auto put = [&](const std::string& name) {
        nlohmann::ordered_json e = nlohmann::ordered_json::object();
        for (const char* k : kStatKeysV21) e[k] = nlohmann::ordered_json::parse(stats[name][k].dump());
        ordered_stats[name] = e;
      };
      for (const auto& f : spec.features) put(f.name);
      for (const auto& c : spec.cameras) put(c.key);
      for (std::size_t k = spec.features.size(); k < all_features.size(); ++k) put(all_features[k].name);
      sline["stats"] = ordered_stats;
      stats_rows.push_back(nlohmann::json::parse(sline.dump()));
    } else {
      nlohmann::json row = nlohmann::json::object();
      row["episode_index"] = episode_index;
      row["tasks"] = ep_tasks;
      row["length"] = n;
      row["data/chunk_index"] = 0;
      row["data/file_index"] = 0;
      row["dataset_from_index"] = total_frames;
      row["dataset_to_index"] = total_frames + n;
      for (const auto& c : spec.cameras) {
        const std::string p = "videos/" + c.key + "/";
        row[p + "chunk_index"] = 0;
        row[p + "file_index"] = 0;
        row[p + "from_timestamp"] = static_cast<double>(video_frames_before) / spec.fps;
        row[p + "to_timestamp"] = static_cast<double>(video_frames_before + n) / spec.fps;
      }
      for (const auto& [name, entry] : stats.items()) {
        for (const char* k : kStatKeysV3) row["stats/" + name + "/" + k] = entry[k];
      }
      row["meta/episodes/chunk_index"] = 0;
      row["meta/episodes/file_index"] = 0;
      episode_rows.push_back(std::move(row));
    }
    for (auto& [name, v] : episode_values) {
      auto& all = all_values[name];
      all.insert(all.end(), v.begin(), v.end());
      v.clear();
    }
    total_frames += n;
    video_frames_before += n;
    episode_frames = 0;
  }

  static nlohmann::json histogram_stats_json(const ImageHistogram& h) { return h.stats_json(); }
};

LeRobotWriter::LeRobotWriter(fs::path root, DatasetSpec spec) : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.root = root;
  w.spec = std::move(spec);
  w.v21 = parse_codebase_version(w.spec.codebase_version) == "v2.1";
  std::error_code ec;
  if (fs::exists(root, ec)) throw UserError(root.string() + ": output already exists");
  if (w.spec.fps <= 0)
    throw UserError("dataset spec: fps must be positive, got " + std::to_string(w.spec.fps));
  std::set<std::string> names;
  static const std::set<std::string> kDefaults = {"timestamp", "frame_index", "episode_index", "index",
                                                  "task_index"};
  for (const auto& f : w.spec.features) {
    if (!arrow_type(f.dtype))
      throw UserError("feature '" + f.name + "': unsupported dtype '" + f.dtype + "'");
    if (f.dim < 1) throw UserError("feature '" + f.name + "': dim must be >= 1");
    if (f.name.empty() || f.name.find('/') != std::string::npos) {
      throw UserError("feature '" + f.name + "': names must be non-empty and contain no '/'");
    }
    if (kDefaults.count(f.name) || !names.insert(f.name).second)
      throw UserError("feature '" + f.name + "' repeated or reserved");
  }
  for (const auto& c : w.spec.cameras) {
    if (c.key.empty() || c.key.find('/') != std::string::npos || !names.insert(c.key).second) {
      throw UserError("camera '" + c.key + "': bad or repeated key");
    }
  }
  for (const auto& t : w.spec.tasks) {
    if (t.empty() || std::find(w.tasks.begin(), w.tasks.end(), t) != w.tasks.end()) {
      throw UserError("dataset spec: task '" + t + "' empty or repeated");
    }
    w.tasks.push_back(t);
  }
  for (const auto& k : w.spec.omit_videos) {
    if (!w.spec.video_info.count(k))
      throw UserError("dataset spec: omitted camera '" + k + "' needs its video_info");
  }
  w.all_features = w.spec.features;
  w.all_features.push_back({"timestamp", "float32", 1, nullptr});
  for (const char* n : {"frame_index", "episode_index", "index", "task_index"})
    w.all_features.push_back({n, "int64", 1, nullptr});

  const fs::path parent = root.has_parent_path() ? root.parent_path() : fs::path(".");
  fs::create_directories(parent, ec);
  remove_stale_temps(root);
  w.tmp = temp_path_for(root);
  if (!fs::create_directories(w.tmp / "data", ec) || ec) {
    throw UserError(w.tmp.string() + ": cannot create temporary dataset directory: " + ec.message());
  }
  try {
    arrow::FieldVector fields;
    for (const auto& f : w.all_features) {
      auto type = arrow_type(f.dtype);
      // datasets 3.x (lerobot 0.3.x) names the list's child "element".
      auto list =
          w.v21 ? arrow::fixed_size_list(arrow::field("element", type), static_cast<std::int32_t>(f.dim))
                : arrow::fixed_size_list(type, static_cast<std::int32_t>(f.dim));
      fields.push_back(arrow::field(f.name, f.dim == 1 ? type : list));
    }
    auto md = arrow::key_value_metadata({"huggingface"}, {hf_features_metadata(w.all_features, w.v21)});
    w.schema = arrow::schema(fields, md);
    if (!w.v21) {
      fs::create_directories(w.tmp / "data/chunk-000");
      w.data = std::make_unique<detail::ParquetStreamWriter>(w.data_file(0), w.schema);
    }
  } catch (...) {
    w.data.reset();
    fs::remove_all(w.tmp, ec);
    throw;
  }
  w.encoders.resize(w.spec.cameras.size());
  w.copiers.resize(w.spec.cameras.size());
  w.encoder_names.resize(w.spec.cameras.size());
  w.episode_hist.assign(w.spec.cameras.size(), {});
  w.total_hist.assign(w.spec.cameras.size(), {});
  w.hist_complete.assign(w.spec.cameras.size(), true);
  w.camera_episode_stats.assign(w.spec.cameras.size(), {});
}

LeRobotWriter::~LeRobotWriter() {
  Impl& w = *impl_;
  if (!w.finalized) {
    w.encoders.clear();
    w.copiers.clear();
    w.data.reset();
    std::error_code ec;
    fs::remove_all(w.tmp, ec);
  }
}

void LeRobotWriter::add_frame(const FrameData& frame) {
  Impl& w = *impl_;
  if (w.finalized) throw UserError(w.root.string() + ": add_frame after finalize");
  if (w.mode == Impl::Mode::kEpisodes) throw UserError(w.root.string() + ": add_frame after add_episode");
  for (const auto& [name, v] : frame.values) {
    const FeatureSpec* f = w.feature(name);
    if (!f) throw UserError("add_frame: unknown feature '" + name + "'");
    if (static_cast<std::int64_t>(v.size()) != f->dim) {
      throw UserError("add_frame: feature '" + name + "' has " + std::to_string(v.size()) +
                      " values, expected " + std::to_string(f->dim));
    }
  }
  for (const auto& f : w.spec.features) {
    if (!frame.values.count(f.name)) throw UserError("add_frame: feature '" + f.name + "' missing");
  }
  for (const auto& [key, img] : frame.images) {
    bool known = false;
    for (const auto& c : w.spec.cameras) known |= c.key == key;
    if (!known) throw UserError("add_frame: unknown camera '" + key + "'");
  }
  for (const auto& c : w.spec.cameras) {
    auto it = frame.images.find(c.key);
    if (it == frame.images.end()) throw UserError("add_frame: image '" + c.key + "' missing");
    if (it->second.width != c.width || it->second.height != c.height || !it->second.data) {
      throw UserError("add_frame: image '" + c.key + "' is " + std::to_string(it->second.width) + "x" +
                      std::to_string(it->second.height) + ", expected " + std::to_string(c.width) + "x" +
                      std::to_string(c.height));
    }
  }
  w.mode = Impl::Mode::kFrames;
  for (std::size_t i = 0; i < w.spec.cameras.size(); ++i) {
    if (!w.encoders[i]) w.encoders[i] = w.new_encoder(i, w.next_episode());
    const ConstImageView& img = frame.images.at(w.spec.cameras[i].key);
    w.encoders[i]->add_frame(img);
    w.episode_hist[i].add(img);
  }
  for (const auto& f : w.spec.features) {
    auto& dst = w.episode_values[f.name];
    const auto& src = frame.values.at(f.name);
    for (double x : src) dst.push_back(f.dtype == "float32" ? static_cast<double>(static_cast<float>(x)) : x);
  }
  ++w.episode_frames;
}

void LeRobotWriter::save_episode(const std::string& task) {
  Impl& w = *impl_;
  if (w.finalized) throw UserError(w.root.string() + ": save_episode after finalize");
  if (w.episode_frames == 0) throw UserError("save_episode: the episode has no frames");
  if (task.empty()) throw UserError("save_episode: task must be non-empty");
  if (w.v21) {
    for (auto& e : w.encoders) {
      if (e) e->finish();
    }
  }
  w.finish_episode({task}, nlohmann::json::object());
  if (w.v21) {
    for (auto& e : w.encoders) e.reset();
  }
}

std::vector<std::string> LeRobotWriter::add_episode(const EpisodeInput& in) {
  Impl& w = *impl_;
  const std::string what = w.root.string() + ": episode " + std::to_string(w.next_episode());
  if (w.finalized) throw UserError(w.root.string() + ": add_episode after finalize");
  if (w.mode == Impl::Mode::kFrames) throw UserError(w.root.string() + ": add_episode after add_frame");
  if (in.length <= 0) throw UserError(what + ": length must be positive");
  if (in.tasks.empty() || in.tasks.front().empty()) throw UserError(what + ": needs a task");
  for (const auto& f : w.spec.features) {
    auto it = in.values.find(f.name);
    if (it == in.values.end()) throw UserError(what + ": feature '" + f.name + "' missing");
    if (static_cast<std::int64_t>(it->second.size()) != in.length * f.dim) {
      throw UserError(what + ": feature '" + f.name + "' has " + std::to_string(it->second.size()) +
                      " values, expected " + std::to_string(in.length * f.dim));
    }
  }
  if (!in.timestamp.empty() && static_cast<std::int64_t>(in.timestamp.size()) != in.length) {
    throw UserError(what + ": timestamp has " + std::to_string(in.timestamp.size()) + " values, expected " +
                    std::to_string(in.length));
  }
  w.mode = Impl::Mode::kEpisodes;
  std::vector<std::string> reencoded;
  const std::int64_t ep = w.next_episode();
  for (std::size_t i = 0; i < w.spec.cameras.size(); ++i) {
    const CameraInfo& cam = w.spec.cameras[i];
    if (w.omitted(cam.key)) continue;
    auto it = in.videos.find(cam.key);
    if (it == in.videos.end()) throw UserError(what + ": no video for camera '" + cam.key + "'");
    const VideoSegment& seg = it->second;
    const bool need_stats = (w.v21 ? carried_stats(in.stats, cam.key, "float32", kStatKeysV21)
                                   : carried_stats(in.stats, cam.key, "float32", kStatKeysV3))
                                .is_null();
    std::int64_t frames = 0;
    if (seg.copy) {
      if (!w.v21 && w.encoders[i])
        throw UserError(what + ": camera '" + cam.key + "' mixes copied and re-encoded video");
      if (w.v21) {
        const fs::path p = w.video_file(cam.key, ep);
        fs::create_directories(p.parent_path());
        VideoPacketWriter pw(p, w.spec.fps);
        frames = pw.append(seg.file, seg.from_s, seg.to_s);
        if (frames == in.length) pw.finish();
      } else {
        if (!w.copiers[i]) {
          const fs::path p = w.video_file(cam.key, ep);
          fs::create_directories(p.parent_path());
          w.copiers[i] = std::make_unique<VideoPacketWriter>(p, w.spec.fps);
        }
        frames = w.copiers[i]->append(seg.file, seg.from_s, seg.to_s);
      }
      if (need_stats) {
        VideoDecoder dec(seg.file, seg.from_s,
                         std::isfinite(seg.to_s) ? std::optional<double>(seg.to_s) : std::nullopt);
        ImageRGB8 img;
        while (dec.next(img)) w.episode_hist[i].add(img.view());
      }
    } else {
      if (!w.v21 && w.copiers[i])
        throw UserError(what + ": camera '" + cam.key + "' mixes copied and re-encoded video");
      if (!w.encoders[i]) w.encoders[i] = w.new_encoder(i, ep);
      VideoDecoder dec(seg.file, seg.from_s,
                       std::isfinite(seg.to_s) ? std::optional<double>(seg.to_s) : std::nullopt);
      ImageRGB8 img;
      while (frames < in.length && dec.next(img)) {
        if (img.width != cam.width || img.height != cam.height) {
          throw UserError(seg.file.string() + ": frames are " + std::to_string(img.width) + "x" +
                          std::to_string(img.height) + ", info.json says " + std::to_string(cam.width) + "x" +
                          std::to_string(cam.height));
        }
        w.encoders[i]->add_frame(img.view());
        if (need_stats) w.episode_hist[i].add(img.view());
        ++frames;
      }
      if (w.v21 && frames == in.length) {
        w.encoders[i]->finish();
        w.encoders[i].reset();
      }
      reencoded.push_back(cam.key);
    }
    if (frames != in.length) {
      throw UserError(seg.file.string() + ": " + std::to_string(frames) + " frames of camera '" + cam.key +
                      "' for episode " + std::to_string(ep) + ", which has " + std::to_string(in.length));
    }
  }
  for (const auto& f : w.spec.features) {
    auto& dst = w.episode_values[f.name];
    for (double x : in.values.at(f.name))
      dst.push_back(f.dtype == "float32" ? static_cast<double>(static_cast<float>(x)) : x);
  }
  w.episode_timestamps = in.timestamp;
  if (!in.task_index.empty()) {
    if (static_cast<std::int64_t>(in.task_index.size()) != in.length)
      throw UserError(what + ": task_index has the wrong length");
    for (double t : in.task_index) {
      if (!(t >= 0) || t >= static_cast<double>(w.tasks.size())) {
        throw UserError(what + ": task_index " + std::to_string(t) + " names no registered task");
      }
    }
  }
  w.episode_task_index = in.task_index;
  w.episode_frames = in.length;
  w.finish_episode(in.tasks, in.stats);
  return reencoded;
}

void LeRobotWriter::add_meta_copy(const std::string& relative_name, const fs::path& source) {
  const fs::path p(relative_name);
  if (p.is_absolute() || relative_name.find("..") != std::string::npos || relative_name.empty()) {
    throw UserError("add_meta_copy: bad name '" + relative_name + "'");
  }
  impl_->meta_copies[relative_name] = source;
}

void LeRobotWriter::add_meta_file(const std::string& relative_name, const nlohmann::json& content) {
  const fs::path p(relative_name);
  if (p.is_absolute() || relative_name.find("..") != std::string::npos || relative_name.empty()) {
    throw UserError("add_meta_file: bad name '" + relative_name + "'");
  }
  impl_->meta_files[relative_name] = content;
}

void LeRobotWriter::finalize() {
  Impl& w = *impl_;
  if (w.finalized) return;
  if (w.episode_frames != 0)
    throw UserError(w.root.string() + ": finalize with an unsaved episode (call save_episode)");
  if (w.episode_rows.empty()) throw UserError(w.root.string() + ": finalize without any episode");
  if (w.data) w.data->close();
  for (auto& e : w.encoders) {
    if (e) e->finish();
  }
  for (auto& c : w.copiers) {
    if (c) c->finish();
  }
  // The info block of each camera: probed from the written file (episode 0's in v2.1), or the
  // source's for omitted cameras and, where given, for copied ones.
  std::vector<nlohmann::ordered_json> vinfos;
  for (std::size_t i = 0; i < w.spec.cameras.size(); ++i) {
    const auto& c = w.spec.cameras[i];
    auto given = w.spec.video_info.find(c.key);
    const bool encoded = w.mode == Impl::Mode::kFrames || (!w.v21 && !w.copiers[i] && !w.omitted(c.key));
    if (given != w.spec.video_info.end() && !encoded) {
      // DatasetSpec's json sorts keys; put the ones this writer writes back in its own order.
      nlohmann::ordered_json block = nlohmann::ordered_json::object();
      for (const char* k : {"video.height", "video.width", "video.codec", "video.pix_fmt",
                            "video.is_depth_map", "video.fps", "video.channels", "has_audio", "is_depth_map",
                            "video.g", "video.crf", "video.preset", "video.fast_decode", "video.encoder"}) {
        if (given->second.contains(k)) block[k] = nlohmann::ordered_json::parse(given->second[k].dump());
      }
      for (const auto& [k, v] : given->second.items()) {
        if (!block.contains(k)) block[k] = nlohmann::ordered_json::parse(v.dump());
      }
      vinfos.push_back(std::move(block));
      continue;
    }
    const VideoProbe pr = probe_video(w.video_file(c.key, 0));
    nlohmann::ordered_json vinfo = {
        {"video.height", pr.height},   {"video.width", pr.width},
        {"video.codec", pr.codec},     {"video.pix_fmt", pr.pix_fmt},
        {"video.is_depth_map", false}, {"video.fps", static_cast<int>(std::lround(pr.fps))},
        {"video.channels", 3},         {"has_audio", pr.has_audio}};
    if (!w.v21) {
      vinfo["is_depth_map"] = false;
      vinfo["video.g"] = w.spec.video.gop;
      vinfo["video.crf"] = w.spec.video.crf;
      vinfo["video.preset"] = w.spec.video.preset;
      vinfo["video.fast_decode"] = 0;
      vinfo["video.encoder"] = w.encoder_names[i];
    }
    vinfos.push_back(vinfo);
  }

  const fs::path meta = w.tmp / "meta";
  fs::create_directories(meta);

  // info.json
  nlohmann::ordered_json features = nlohmann::ordered_json::object();
  for (const auto& f : w.spec.features)
    features[f.name] = {{"dtype", f.dtype}, {"shape", {f.dim}}, {"names", f.names}};
  for (std::size_t i = 0; i < w.spec.cameras.size(); ++i) {
    const auto& c = w.spec.cameras[i];
    features[c.key] = {{"dtype", "video"},
                       {"shape", {c.height, c.width, 3}},
                       {"names", {"height", "width", "channels"}},
                       {"info", vinfos[i]}};
  }
  for (std::size_t k = w.spec.features.size(); k < w.all_features.size(); ++k) {
    const auto& f = w.all_features[k];
    features[f.name] = {{"dtype", f.dtype}, {"shape", {1}}, {"names", nullptr}};
  }
  nlohmann::ordered_json info = nlohmann::ordered_json::object();
  const auto n_eps = static_cast<std::int64_t>(w.episode_rows.size());
  info["codebase_version"] = w.v21 ? "v2.1" : "v3.0";
  info["robot_type"] =
      w.spec.robot_type.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(w.spec.robot_type);
  info["total_episodes"] = n_eps;
  info["total_frames"] = w.total_frames;
  info["total_tasks"] = static_cast<std::int64_t>(w.tasks.size());
  if (w.v21) {
    info["total_videos"] = n_eps * static_cast<std::int64_t>(w.spec.cameras.size());
    info["total_chunks"] = (n_eps - 1) / kChunksSize + 1;
    info["chunks_size"] = kChunksSize;
  } else {
    info["chunks_size"] = kChunksSize;
    info["data_files_size_in_mb"] = 100;
    info["video_files_size_in_mb"] = 200;
  }
  info["fps"] = w.spec.fps;
  info["splits"] = {{"train", "0:" + std::to_string(n_eps)}};
  info["data_path"] = w.v21 ? kDataPathV21 : kDataPath;
  const char* vpath = w.v21 ? kVideoPathV21 : kVideoPath;
  info["video_path"] =
      w.spec.cameras.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(vpath);
  info["features"] = features;
  write_json_atomic(meta / "info.json", info, 4);

  if (w.v21) {
    std::vector<nlohmann::json> task_rows;
    for (std::size_t i = 0; i < w.tasks.size(); ++i) {
      nlohmann::ordered_json t = nlohmann::ordered_json::object();
      t["task_index"] = static_cast<std::int64_t>(i);
      t["task"] = w.tasks[i];
      task_rows.push_back(nlohmann::json::parse(t.dump()));
    }
    // nlohmann::json sorts keys; lerobot's key order is kept by dumping ordered objects.
    auto ordered_lines = [&](const fs::path& p, const std::vector<nlohmann::json>& rows,
                             const std::vector<std::string>& order) {
      std::string text;
      for (const auto& r : rows) {
        nlohmann::ordered_json o = nlohmann::ordered_json::object();
        for (const auto& k : order) o[k] = nlohmann::ordered_json::parse(r.at(k).dump());
        text += detail::python_json_line(o) + "\n";
      }
      write_text_atomic(p, text);
    };
    ordered_lines(meta / "tasks.jsonl", task_rows, {"task_index", "task"});
    ordered_lines(meta / "episodes.jsonl", w.episode_rows, {"episode_index", "tasks", "length"});
    {
      std::vector<std::string> order;
      for (const auto& f : w.spec.features) order.push_back(f.name);
      for (const auto& c : w.spec.cameras) order.push_back(c.key);
      for (std::size_t k = w.spec.features.size(); k < w.all_features.size(); ++k)
        order.push_back(w.all_features[k].name);
      std::string text;
      for (const auto& r : w.stats_rows) {
        nlohmann::ordered_json o = nlohmann::ordered_json::object();
        o["episode_index"] = r.at("episode_index");
        nlohmann::ordered_json st = nlohmann::ordered_json::object();
        for (const auto& name : order) {
          nlohmann::ordered_json e = nlohmann::ordered_json::object();
          for (const char* k : kStatKeysV21)
            e[k] = nlohmann::ordered_json::parse(r.at("stats").at(name).at(k).dump());
          st[name] = e;
        }
        o["stats"] = st;
        text += detail::python_json_line(o) + "\n";
      }
      write_text_atomic(meta / "episodes_stats.jsonl", text);
    }
  } else {
    fs::create_directories(meta / "episodes/chunk-000");
    // tasks.parquet, as pandas writes a DataFrame indexed by the task string.
    {
      arrow::Int64Builder ib;
      arrow::LargeStringBuilder sb;
      for (std::size_t i = 0; i < w.tasks.size(); ++i) {
        detail::check(ib.Append(static_cast<std::int64_t>(i)), "tasks table");
        detail::check(sb.Append(w.tasks[i]), "tasks table");
      }
      std::shared_ptr<arrow::Array> ia, sa;
      detail::check(ib.Finish(&ia), "tasks table");
      detail::check(sb.Finish(&sa), "tasks table");
      const std::string pandas_md =
          R"({"index_columns": ["__index_level_0__"], "column_indexes": [{"name": null, "field_name": null, )"
          R"("pandas_type": "unicode", "numpy_type": "object", "metadata": {"encoding": "UTF-8"}}], "columns": [)"
          R"({"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64", )"
          R"("metadata": null}, {"name": null, "field_name": "__index_level_0__", "pandas_type": "unicode", )"
          R"("numpy_type": "object", "metadata": null}], "creator": {"library": "gazeprompt", "version": "0.1"}, )"
          R"("pandas_version": "2.2.0"})";
      auto schema = arrow::schema({arrow::field("task_index", arrow::int64()),
                                   arrow::field("__index_level_0__", arrow::large_utf8())},
                                  arrow::key_value_metadata({"pandas"}, {pandas_md}));
      detail::write_table(meta / "tasks.parquet", *arrow::Table::Make(schema, {ia, sa}), 1 << 20);
    }

    // meta/episodes/chunk-000/file-000.parquet: one row per episode, columns in LeRobot's order.
    {
      std::vector<OutColumn> cols;
      const nlohmann::json& first = w.episode_rows.front();
      // nlohmann::json sorts keys; LeRobot's column order is rebuilt explicitly.
      std::vector<std::string> keys = {"episode_index",    "tasks",           "length",
                                       "data/chunk_index", "data/file_index", "dataset_from_index",
                                       "dataset_to_index"};
      for (const auto& c : w.spec.cameras) {
        for (const char* s : {"chunk_index", "file_index", "from_timestamp", "to_timestamp"})
          keys.push_back("videos/" + c.key + "/" + s);
      }
      std::vector<std::pair<std::string, std::string>> stat_feats;  // name, dtype
      for (const auto& f : w.spec.features) stat_feats.emplace_back(f.name, f.dtype);
      for (const auto& c : w.spec.cameras) stat_feats.emplace_back(c.key, "image");
      for (std::size_t k = w.spec.features.size(); k < w.all_features.size(); ++k) {
        stat_feats.emplace_back(w.all_features[k].name, w.all_features[k].dtype);
      }
      for (const auto& [name, dtype] : stat_feats) {
        for (const char* s : {"min", "max", "mean", "std", "count", "q01", "q10", "q50", "q90", "q99"}) {
          keys.push_back("stats/" + name + "/" + s);
        }
      }
      keys.push_back("meta/episodes/chunk_index");
      keys.push_back("meta/episodes/file_index");
      std::map<std::string, std::string> stat_dtype;
      for (const auto& [name, dtype] : stat_feats) stat_dtype[name] = dtype;
      for (const auto& k : keys) {
        OutColumn c;
        c.name = k;
        const nlohmann::json& sample = first.at(k);
        if (k == "tasks") {
          c.type = arrow::list(arrow::utf8());
        } else if (k.rfind("stats/", 0) == 0) {
          const std::string stat = k.substr(k.rfind('/') + 1);
          const std::string feat = k.substr(6, k.rfind('/') - 6);
          const bool typed = stat == "min" || stat == "max";
          if (stat == "count")
            c.type = arrow::list(arrow::int64());
          else
            c.type = json_list_type(sample, stat_dtype[feat], typed);
        } else if (sample.is_number_float()) {
          c.type = arrow::float64();
        } else {
          c.type = arrow::int64();
        }
        for (const auto& r : w.episode_rows) c.rows.push_back(r.at(k));
        cols.push_back(std::move(c));
      }
      arrow::FieldVector fields;
      std::vector<std::shared_ptr<arrow::Array>> arrays;
      for (const auto& c : cols) {
        fields.push_back(arrow::field(c.name, c.type));
        arrays.push_back(build_array(c));
      }
      detail::write_table(meta / "episodes/chunk-000/file-000.parquet",
                          *arrow::Table::Make(arrow::schema(fields), arrays), 1 << 20);
    }

    // stats.json: global statistics over all frames.
    {
      nlohmann::json stats = nlohmann::json::object();
      for (const auto& f : w.all_features)
        stats[f.name] = stats_json(compute_stats(w.all_values[f.name], f.dim), f.dtype, false);
      for (std::size_t i = 0; i < w.spec.cameras.size(); ++i) {
        stats[w.spec.cameras[i].key] =
            w.hist_complete[i] ? w.total_hist[i].stats_json() : aggregate_stats(w.camera_episode_stats[i]);
      }
      write_json_atomic(meta / "stats.json", stats, 4);
    }
  }
  for (const auto& [name, source] : w.meta_copies) {
    const fs::path p = meta / name;
    fs::create_directories(p.parent_path());
    std::error_code cec;
    fs::copy_file(source, p, fs::copy_options::overwrite_existing, cec);
    if (cec) throw UserError(source.string() + ": cannot copy into the dataset: " + cec.message());
  }
  for (const auto& [name, content] : w.meta_files) {
    const fs::path p = meta / name;
    fs::create_directories(p.parent_path());
    write_json_atomic(p, content, 4);
  }

  std::error_code ec;
  if (fs::exists(w.root, ec))
    throw UserError(w.root.string() + ": output appeared while writing; not replaced");
  w.finalized = true;
  commit_temp(w.tmp, w.root);
}

}  // namespace gp::io
