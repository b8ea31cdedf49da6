#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numeric>
#include <set>
#include <system_error>
#include <unistd.h>

#include "core/error.h"
#include "io/image_stats.h"
#include "io/lerobot.h"
#include "io/lerobot_meta.h"
#include "io/parquet_util.h"

namespace gp::io {
namespace fs = std::filesystem;

namespace {

constexpr const char* kDataPath = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet";
constexpr const char* kVideoPath = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4";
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
      if (image) a.push_back(nlohmann::json::array({nlohmann::json::array({x})}));
      else if (typed && dtype == "bool") a.push_back(x != 0.0);
      else if (typed && dtype == "int64") a.push_back(static_cast<std::int64_t>(x));
      else a.push_back(x);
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
std::shared_ptr<arrow::DataType> json_list_type(const nlohmann::json& sample, const std::string& dtype, bool typed) {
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
      detail::check(static_cast<arrow::StringBuilder*>(b.get())->Append(r.get<std::string>()), "episodes table");
    } else if (c.type->id() == arrow::Type::LIST && c.type->field(0)->type()->id() == arrow::Type::STRING) {
      auto* lb = static_cast<arrow::ListBuilder*>(b.get());
      detail::check(lb->Append(), "episodes table");
      for (const auto& s : r) {
        detail::check(static_cast<arrow::StringBuilder*>(lb->value_builder())->Append(s.get<std::string>()), "episodes table");
      }
    } else {
      append_json(b.get(), r);
    }
  }
  std::shared_ptr<arrow::Array> out;
  detail::check(b->Finish(&out), "episodes table");
  return out;
}

std::string hf_features_metadata(const std::vector<FeatureSpec>& features) {
  nlohmann::json f = nlohmann::json::object();
  for (const auto& s : features) {
    nlohmann::json value = {{"dtype", s.dtype}, {"_type", "Value"}};
    if (s.dim == 1) {
      f[s.name] = value;
    } else {
      f[s.name] = {{"feature", value}, {"length", s.dim}, {"_type", "List"}};
    }
  }
  return nlohmann::json{{"info", {{"features", f}}}}.dump();
}

}  // namespace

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
  std::vector<FeatureSpec> all_features;  // spec.features + the 5 default columns
  std::shared_ptr<arrow::Schema> schema;
  std::unique_ptr<detail::ParquetStreamWriter> data;
  std::vector<std::unique_ptr<VideoEncoder>> encoders;  // per camera
  std::vector<ImageHistogram> episode_hist, total_hist;      // per camera
  std::map<std::string, std::vector<double>> episode_values, all_values;
  std::vector<std::string> tasks;
  std::int64_t episode_frames = 0;
  std::int64_t total_frames = 0;
  std::int64_t video_frames_before = 0;  // frames already in each camera's MP4
  std::vector<nlohmann::json> episode_rows;
  std::map<std::string, nlohmann::json> meta_files;
  bool finalized = false;

  const FeatureSpec* feature(const std::string& name) const {
    for (const auto& f : spec.features) {
      if (f.name == name) return &f;
    }
    return nullptr;
  }

  void write_episode_data(std::int64_t episode_index, std::int64_t task_index) {
    const std::int64_t n = episode_frames;
    std::vector<std::shared_ptr<arrow::Array>> arrays;
    for (const auto& f : all_features) {
      const std::vector<double>& v = episode_values[f.name];
      std::unique_ptr<arrow::ArrayBuilder> b;
      auto type = arrow_type(f.dtype);
      auto full = f.dim == 1 ? type : arrow::fixed_size_list(type, static_cast<std::int32_t>(f.dim));
      detail::check(arrow::MakeBuilder(arrow::default_memory_pool(), full, &b), "data table");
      arrow::ArrayBuilder* vb = b.get();
      if (f.dim != 1) vb = static_cast<arrow::FixedSizeListBuilder*>(b.get())->value_builder();
      for (std::int64_t i = 0; i < n; ++i) {
        if (f.dim != 1) detail::check(static_cast<arrow::FixedSizeListBuilder*>(b.get())->Append(), "data table");
        for (std::int64_t k = 0; k < f.dim; ++k) {
          const double x = v[i * f.dim + k];
          arrow::Status st;
          if (f.dtype == "float32") st = static_cast<arrow::FloatBuilder*>(vb)->Append(static_cast<float>(x));
          else if (f.dtype == "float64") st = static_cast<arrow::DoubleBuilder*>(vb)->Append(x);
          else if (f.dtype == "int64") st = static_cast<arrow::Int64Builder*>(vb)->Append(static_cast<std::int64_t>(x));
          else st = static_cast<arrow::BooleanBuilder*>(vb)->Append(x != 0.0);
          detail::check(st, "data table");
        }
      }
      std::shared_ptr<arrow::Array> a;
      detail::check(b->Finish(&a), "data table");
      arrays.push_back(a);
    }
    (void)episode_index;
    (void)task_index;
    data->write(*arrow::Table::Make(schema, arrays, n));
  }
};

LeRobotWriter::LeRobotWriter(fs::path root, DatasetSpec spec) : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.root = root;
  w.spec = std::move(spec);
  std::error_code ec;
  if (fs::exists(root, ec)) throw UserError(root.string() + ": output already exists");
  if (w.spec.fps <= 0) throw UserError("dataset spec: fps must be positive, got " + std::to_string(w.spec.fps));
  std::set<std::string> names;
  static const std::set<std::string> kDefaults = {"timestamp", "frame_index", "episode_index", "index", "task_index"};
  for (const auto& f : w.spec.features) {
    if (!arrow_type(f.dtype)) throw UserError("feature '" + f.name + "': unsupported dtype '" + f.dtype + "'");
    if (f.dim < 1) throw UserError("feature '" + f.name + "': dim must be >= 1");
    if (f.name.empty() || f.name.find('/') != std::string::npos) {
      throw UserError("feature '" + f.name + "': names must be non-empty and contain no '/'");
    }
    if (kDefaults.count(f.name) || !names.insert(f.name).second) throw UserError("feature '" + f.name + "' repeated or reserved");
  }
  for (const auto& c : w.spec.cameras) {
    if (c.key.empty() || c.key.find('/') != std::string::npos || !names.insert(c.key).second) {
      throw UserError("camera '" + c.key + "': bad or repeated key");
    }
  }
  w.all_features = w.spec.features;
  w.all_features.push_back({"timestamp", "float32", 1, nullptr});
  for (const char* n : {"frame_index", "episode_index", "index", "task_index"}) w.all_features.push_back({n, "int64", 1, nullptr});

  const fs::path parent = root.has_parent_path() ? root.parent_path() : fs::path(".");
  fs::create_directories(parent, ec);
  static std::atomic<int> counter{0};
  std::string tmp_name(1, '.');
  tmp_name += root.filename().string();
  tmp_name += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + "-" +
              std::to_string(std::chrono::steady_clock::now().time_since_epoch().count() % 1000000);
  w.tmp = parent / tmp_name;
  if (!fs::create_directories(w.tmp / "data/chunk-000", ec) || ec) {
    throw UserError(w.tmp.string() + ": cannot create temporary dataset directory: " + ec.message());
  }
  try {
    arrow::FieldVector fields;
    for (const auto& f : w.all_features) {
      auto type = arrow_type(f.dtype);
      fields.push_back(arrow::field(f.name, f.dim == 1 ? type : arrow::fixed_size_list(type, static_cast<std::int32_t>(f.dim))));
    }
    auto md = arrow::key_value_metadata({"huggingface"}, {hf_features_metadata(w.all_features)});
    w.schema = arrow::schema(fields, md);
    w.data = std::make_unique<detail::ParquetStreamWriter>(w.tmp / "data/chunk-000/file-000.parquet", w.schema);
    for (const auto& cam : w.spec.cameras) {
      const fs::path dir = w.tmp / "videos" / cam.key / "chunk-000";
      fs::create_directories(dir);
      w.encoders.push_back(std::make_unique<VideoEncoder>(dir / "file-000.mp4", cam.width, cam.height, w.spec.fps, w.spec.video));
    }
  } catch (...) {
    w.encoders.clear();
    w.data.reset();
    fs::remove_all(w.tmp, ec);
    throw;
  }
  w.episode_hist.assign(w.spec.cameras.size(), {});
  w.total_hist.assign(w.spec.cameras.size(), {});
}

LeRobotWriter::~LeRobotWriter() {
  Impl& w = *impl_;
  if (!w.finalized) {
    w.encoders.clear();
    w.data.reset();
    std::error_code ec;
    fs::remove_all(w.tmp, ec);
  }
}

void LeRobotWriter::add_frame(const FrameData& frame) {
  Impl& w = *impl_;
  if (w.finalized) throw UserError(w.root.string() + ": add_frame after finalize");
  for (const auto& [name, v] : frame.values) {
    const FeatureSpec* f = w.feature(name);
    if (!f) throw UserError("add_frame: unknown feature '" + name + "'");
    if (static_cast<std::int64_t>(v.size()) != f->dim) {
      throw UserError("add_frame: feature '" + name + "' has " + std::to_string(v.size()) + " values, expected " +
                      std::to_string(f->dim));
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
  for (std::size_t i = 0; i < w.spec.cameras.size(); ++i) {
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
  auto tit = std::find(w.tasks.begin(), w.tasks.end(), task);
  const auto task_index = static_cast<std::int64_t>(tit - w.tasks.begin());
  if (tit == w.tasks.end()) w.tasks.push_back(task);
  const auto episode_index = static_cast<std::int64_t>(w.episode_rows.size());
  const std::int64_t n = w.episode_frames;
  for (std::int64_t i = 0; i < n; ++i) {
    w.episode_values["timestamp"].push_back(static_cast<double>(static_cast<float>(static_cast<double>(i) / w.spec.fps)));
    w.episode_values["frame_index"].push_back(static_cast<double>(i));
    w.episode_values["episode_index"].push_back(static_cast<double>(episode_index));
    w.episode_values["index"].push_back(static_cast<double>(w.total_frames + i));
    w.episode_values["task_index"].push_back(static_cast<double>(task_index));
  }
  w.write_episode_data(episode_index, task_index);

  nlohmann::json row = nlohmann::json::object();
  row["episode_index"] = episode_index;
  row["tasks"] = nlohmann::json::array({task});
  row["length"] = n;
  row["data/chunk_index"] = 0;
  row["data/file_index"] = 0;
  row["dataset_from_index"] = w.total_frames;
  row["dataset_to_index"] = w.total_frames + n;
  for (const auto& c : w.spec.cameras) {
    const std::string p = "videos/" + c.key + "/";
    row[p + "chunk_index"] = 0;
    row[p + "file_index"] = 0;
    row[p + "from_timestamp"] = static_cast<double>(w.video_frames_before) / w.spec.fps;
    row[p + "to_timestamp"] = static_cast<double>(w.video_frames_before + n) / w.spec.fps;
  }
  auto add_stats = [&](const std::string& name, const NumStats& s, const std::string& dtype, bool image) {
    nlohmann::json j = stats_json(s, dtype, image);
    for (const char* k : {"min", "max", "mean", "std", "count", "q01", "q10", "q50", "q90", "q99"}) {
      row["stats/" + name + "/" + k] = j[k];
    }
  };
  for (const auto& f : w.spec.features) add_stats(f.name, compute_stats(w.episode_values[f.name], f.dim), f.dtype, false);
  for (std::size_t i = 0; i < w.spec.cameras.size(); ++i) {
    add_stats(w.spec.cameras[i].key, histogram_stats(w.episode_hist[i]), "float32", true);
    w.total_hist[i].merge(w.episode_hist[i]);
    w.episode_hist[i] = ImageHistogram{};
  }
  for (std::size_t k = w.spec.features.size(); k < w.all_features.size(); ++k) {
    const auto& f = w.all_features[k];
    add_stats(f.name, compute_stats(w.episode_values[f.name], 1), f.dtype, false);
  }
  row["meta/episodes/chunk_index"] = 0;
  row["meta/episodes/file_index"] = 0;
  w.episode_rows.push_back(std::move(row));
  for (auto& [name, v] : w.episode_values) {
    auto& all = w.all_values[name];
    all.insert(all.end(), v.begin(), v.end());
    v.clear();
  }
  w.total_frames += n;
  w.video_frames_before += n;
  w.episode_frames = 0;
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
  if (w.episode_frames != 0) throw UserError(w.root.string() + ": finalize with an unsaved episode (call save_episode)");
  if (w.episode_rows.empty()) throw UserError(w.root.string() + ": finalize without any episode");
  w.data->close();
  std::vector<VideoProbe> probes;
  for (auto& e : w.encoders) e->finish();
  for (const auto& c : w.spec.cameras) probes.push_back(probe_video(w.tmp / "videos" / c.key / "chunk-000/file-000.mp4"));

  const fs::path meta = w.tmp / "meta";
  fs::create_directories(meta / "episodes/chunk-000");

  // info.json
  nlohmann::ordered_json features = nlohmann::ordered_json::object();
  for (const auto& f : w.spec.features) features[f.name] = {{"dtype", f.dtype}, {"shape", {f.dim}}, {"names", f.names}};
  for (std::size_t i = 0; i < w.spec.cameras.size(); ++i) {
    const auto& c = w.spec.cameras[i];
    const auto& pr = probes[i];
    nlohmann::ordered_json vinfo = {{"video.height", pr.height},
                            {"video.width", pr.width},
                            {"video.codec", pr.codec},
                            {"video.pix_fmt", pr.pix_fmt},
                            {"video.is_depth_map", false},
                            {"video.fps", static_cast<int>(std::lround(pr.fps))},
                            {"video.channels", 3},
                            {"has_audio", pr.has_audio},
                            {"is_depth_map", false},
                            {"video.g", w.spec.video.gop},
                            {"video.crf", w.spec.video.crf},
                            {"video.preset", w.spec.video.preset},
                            {"video.fast_decode", 0},
                            {"video.encoder", w.encoders[i]->encoder_name()}};
    features[c.key] = {{"dtype", "video"},
                       {"shape", {c.height, c.width, 3}},
                       {"names", {"height", "width", "channels"}},
                       {"info", vinfo}};
  }
  for (std::size_t k = w.spec.features.size(); k < w.all_features.size(); ++k) {
    const auto& f = w.all_features[k];
    features[f.name] = {{"dtype", f.dtype}, {"shape", {1}}, {"names", nullptr}};
  }
  nlohmann::ordered_json info = nlohmann::ordered_json::object();
  const auto n_eps = static_cast<std::int64_t>(w.episode_rows.size());
  info["codebase_version"] = "v3.0";
  info["robot_type"] = w.spec.robot_type.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(w.spec.robot_type);
  info["total_episodes"] = n_eps;
  info["total_frames"] = w.total_frames;
  info["total_tasks"] = static_cast<std::int64_t>(w.tasks.size());
  info["chunks_size"] = 1000;
  info["data_files_size_in_mb"] = 100;
  info["video_files_size_in_mb"] = 200;
  info["fps"] = w.spec.fps;
  info["splits"] = {{"train", "0:" + std::to_string(n_eps)}};
  info["data_path"] = kDataPath;
  info["video_path"] = w.spec.cameras.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(kVideoPath);
  info["features"] = features;
  detail::write_json_file(meta / "info.json", info);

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
    auto schema = arrow::schema({arrow::field("task_index", arrow::int64()), arrow::field("__index_level_0__", arrow::large_utf8())},
                                arrow::key_value_metadata({"pandas"}, {pandas_md}));
    detail::write_table(meta / "tasks.parquet", *arrow::Table::Make(schema, {ia, sa}), 1 << 20);
  }

  // meta/episodes/chunk-000/file-000.parquet: one row per episode, columns in LeRobot's order.
  {
    std::vector<OutColumn> cols;
    const nlohmann::json& first = w.episode_rows.front();
    // nlohmann::json sorts keys; LeRobot's column order is rebuilt explicitly.
    std::vector<std::string> keys = {"episode_index", "tasks", "length", "data/chunk_index", "data/file_index",
                                     "dataset_from_index", "dataset_to_index"};
    for (const auto& c : w.spec.cameras) {
      for (const char* s : {"chunk_index", "file_index", "from_timestamp", "to_timestamp"}) keys.push_back("videos/" + c.key + "/" + s);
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
        if (stat == "count") c.type = arrow::list(arrow::int64());
        else c.type = json_list_type(sample, stat_dtype[feat], typed);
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
    detail::write_table(meta / "episodes/chunk-000/file-000.parquet", *arrow::Table::Make(arrow::schema(fields), arrays),
                        1 << 20);
  }

  // stats.json: global statistics over all frames.
  {
    nlohmann::json stats = nlohmann::json::object();
    for (const auto& f : w.all_features) stats[f.name] = stats_json(compute_stats(w.all_values[f.name], f.dim), f.dtype, false);
    for (std::size_t i = 0; i < w.spec.cameras.size(); ++i) {
      stats[w.spec.cameras[i].key] = w.total_hist[i].stats_json();
    }
    detail::write_json_file(meta / "stats.json", stats);
  }
  for (const auto& [name, content] : w.meta_files) {
    const fs::path p = meta / name;
    fs::create_directories(p.parent_path());
    detail::write_json_file(p, content);
  }

  std::error_code ec;
  if (fs::exists(w.root, ec)) throw UserError(w.root.string() + ": output appeared while writing; not replaced");
  fs::rename(w.tmp, w.root, ec);
  if (ec) throw UserError(w.root.string() + ": cannot move the finished dataset into place: " + ec.message());
  w.finalized = true;
}

}  // namespace gp::io
