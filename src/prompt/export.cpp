#include "prompt/export.h"

#include <arrow/api.h>
#include <arrow/io/file.h>
#include <parquet/arrow/reader.h>
#include <parquet/arrow/writer.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <exception>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "core/crosshair.h"
#include "core/cue.h"
#include "core/error.h"
#include "core/heatmap.h"
#include "io/convert.h"
#include "io/image_stats.h"
#include "io/lerobot.h"
#include "io/video.h"
#include "prompt/json_util.h"

namespace gp::prompt {

namespace fs = std::filesystem;

namespace {

// A bounded FIFO between pipeline stages; close() wakes everyone and ends pop().
template <class T>
class BoundedQueue {
 public:
  explicit BoundedQueue(std::size_t capacity) : capacity_(capacity) {}
  bool push(T v) {
    std::unique_lock lock(m_);
    not_full_.wait(lock, [&] { return closed_ || q_.size() < capacity_; });
    if (closed_) return false;
    q_.push_back(std::move(v));
    not_empty_.notify_one();
    return true;
  }
  std::optional<T> pop() {
    std::unique_lock lock(m_);
    not_empty_.wait(lock, [&] { return closed_ || !q_.empty(); });
    if (q_.empty()) return std::nullopt;
    T v = std::move(q_.front());
    q_.pop_front();
    not_full_.notify_one();
    return v;
  }
  void close() {
    std::lock_guard lock(m_);
    closed_ = true;
    not_empty_.notify_all();
    not_full_.notify_all();
  }

 private:
  std::size_t capacity_;
  std::mutex m_;
  std::condition_variable not_empty_, not_full_;
  std::deque<T> q_;
  bool closed_ = false;
};

void arrow_ok(const arrow::Status& st, const std::string& what) {
  if (!st.ok()) throw UserError(what + ": " + st.ToString());
}

template <class T>
T arrow_value(arrow::Result<T> r, const std::string& what) {
  if (!r.ok()) throw UserError(what + ": " + r.status().ToString());
  return std::move(r).ValueOrDie();
}

std::shared_ptr<arrow::Table> read_parquet(const fs::path& path) {
  auto file = arrow_value(arrow::io::ReadableFile::Open(path.string()), path.string());
  auto reader = arrow_value(parquet::arrow::OpenFile(file, arrow::default_memory_pool()), path.string());
  std::shared_ptr<arrow::Table> table;
  arrow_ok(reader->ReadTable(&table), path.string());
  return arrow_value(table->CombineChunks(), path.string());
}

void write_parquet(const fs::path& path, const arrow::Table& table) {
  auto out = arrow_value(arrow::io::FileOutputStream::Open(path.string()), path.string());
  auto props = parquet::WriterProperties::Builder().compression(parquet::Compression::SNAPPY)->build();
  auto aprops = parquet::ArrowWriterProperties::Builder().store_schema()->build();
  arrow_ok(parquet::arrow::WriteTable(table, arrow::default_memory_pool(), out, std::max<std::int64_t>(1, table.num_rows()),
                                      props, aprops),
           path.string());
  arrow_ok(out->Close(), path.string());
}

// Appends a JSON value to a builder of a (nested) list / floating / integer type.
void append_json(arrow::ArrayBuilder* b, const nlohmann::json& v, const std::string& what) {
  switch (b->type()->id()) {
    case arrow::Type::LIST: {
      auto* lb = static_cast<arrow::ListBuilder*>(b);
      arrow_ok(lb->Append(), what);
      for (const auto& x : v) append_json(lb->value_builder(), x, what);
      return;
    }
    case arrow::Type::LARGE_LIST: {
      auto* lb = static_cast<arrow::LargeListBuilder*>(b);
      arrow_ok(lb->Append(), what);
      for (const auto& x : v) append_json(lb->value_builder(), x, what);
      return;
    }
    case arrow::Type::FIXED_SIZE_LIST: {
      auto* lb = static_cast<arrow::FixedSizeListBuilder*>(b);
      arrow_ok(lb->Append(), what);
      for (const auto& x : v) append_json(lb->value_builder(), x, what);
      return;
    }
    case arrow::Type::DOUBLE:
      arrow_ok(static_cast<arrow::DoubleBuilder*>(b)->Append(v.get<double>()), what);
      return;
    case arrow::Type::FLOAT:
      arrow_ok(static_cast<arrow::FloatBuilder*>(b)->Append(v.get<float>()), what);
      return;
    case arrow::Type::INT64:
      arrow_ok(static_cast<arrow::Int64Builder*>(b)->Append(static_cast<std::int64_t>(std::lround(v.get<double>()))), what);
      return;
    default:
      throw UserError(what + ": unsupported stats column type " + b->type()->ToString());
  }
}

struct EpisodeVideo {
  std::int64_t episode = 0;
  std::string path;  // the head MP4, relative to the dataset root
  double from_ts = 0.0;
};

std::vector<fs::path> episode_meta_files(const fs::path& root) {
  std::vector<fs::path> files;
  const fs::path dir = root / "meta" / "episodes";
  if (!fs::exists(dir)) throw UserError(dir.string() + ": missing (a v3.0 dataset has meta/episodes/)");
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".parquet") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<double> numeric_column(const arrow::Table& t, const std::string& name, const std::string& what) {
  auto col = t.GetColumnByName(name);
  if (!col) throw UserError(what + ": column '" + name + "' is missing");
  std::vector<double> out;
  for (const auto& chunk : col->chunks()) {
    for (std::int64_t i = 0; i < chunk->length(); ++i) {
      auto s = arrow_value(chunk->GetScalar(i), what);
      auto d = arrow_value(s->CastTo(arrow::float64()), what + ": column '" + name + "'");
      out.push_back(std::static_pointer_cast<arrow::DoubleScalar>(d)->value);
    }
  }
  return out;
}

struct Frame {
  std::size_t group = 0;  // output video file
  std::int64_t episode = 0;
  std::int64_t index = 0;  // frame within the episode
  ImageRGB8 image;
};

nlohmann::json point_json(const std::optional<Vec2>& p) {
  if (!p) return nullptr;
  return nlohmann::json::array({p->x, p->y});
}

}  // namespace

const std::vector<std::string>& export_cue_names() {
  static const std::vector<std::string> names = {"gaze", "kalman-future", "current", "random", "none"};
  return names;
}

ExportSummary export_dataset(const ExportOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (std::find(export_cue_names().begin(), export_cue_names().end(), o.cue) == export_cue_names().end())
    throw UserError("--cue: expected gaze, kalman-future, current, random or none, got '" + o.cue + "'");
  const io::LeRobotDataset ds = io::LeRobotDataset::open(o.in);
  if (fs::exists(o.out)) throw UserError(o.out.string() + ": already exists; not overwritten");
  if (fs::weakly_canonical(o.in) == fs::weakly_canonical(o.out)) throw UserError("--out must differ from --dataset");

  ExportSummary summary;
  std::string head = o.head_key;
  if (head.empty()) {
    for (const auto& c : ds.cameras())
      if (c.key == "observation.images.cam_high") head = c.key;
    if (head.empty() && !ds.cameras().empty()) head = ds.cameras().front().key;
  }
  const io::CameraInfo* cam = nullptr;
  for (const auto& c : ds.cameras())
    if (c.key == head) cam = &c;
  if (!cam) throw UserError(o.in.string() + ": no video feature '" + head + "' (--head-key)");
  summary.head_key = head;
  if (o.cue == "gaze" && !ds.has_feature("observation.gaze"))
    throw UserError(o.in.string() + ": --cue gaze needs the observation.gaze feature");

  // The output's layout: the input itself when the formats agree, else the input converted to
  // the target format without the head camera's videos (written below).
  const std::string target = io::parse_codebase_version(o.format);
  // Appended piecewise: `"." + string + ...` trips GCC 12's false -Wrestrict (bug 105329).
  std::string conv_name = ".";
  conv_name += o.out.filename().string();
  conv_name += ".convert";
  const fs::path conv = o.out.parent_path() / conv_name;
  std::error_code cec;
  fs::remove_all(conv, cec);
  struct ConvGuard {
    fs::path p;
    ~ConvGuard() {
      std::error_code e;
      if (!p.empty()) fs::remove_all(p, e);
    }
  } conv_guard;
  fs::path layout_root = o.in;
  if (o.aux_grid != 0 && (o.aux_grid < 1 || o.aux_grid > 256))
    throw UserError("--aux-targets: grid must be in [1, 256], got " + std::to_string(o.aux_grid));
  if (o.aux_grid > 0 && !(o.aux_sigma > 0)) throw UserError("--aux-sigma must be positive, got " + std::to_string(o.aux_sigma));
  if (o.aux_grid > 0 && !ds.has_feature("observation.gaze"))
    throw UserError(o.in.string() + ": --aux-targets needs the observation.gaze feature");
  // A shard's layout is the converted shard: its episode e is the input's episode e + first_ep.
  const std::int64_t first_ep = o.shard.begin(ds.num_episodes());
  if (target != ds.codebase_version() || o.aux_grid > 0 || !o.shard.whole()) {
    io::ConvertOptions co;
    if (o.aux_grid > 0) {
      const int w = cam->width, h = cam->height, g = o.aux_grid;
      const double sigma = o.aux_sigma;
      io::ExtraFeature x;
      x.spec = {"observation.gaze_heatmap", "float32", static_cast<std::int64_t>(g) * g, nullptr};
      x.compute = [w, h, g, sigma](const std::map<std::string, io::Column>& cols, std::int64_t n) {
        const io::Column& gz = cols.at("observation.gaze");
        auto valid = cols.find("observation.gaze_valid");
        std::vector<double> out;
        out.reserve(static_cast<std::size_t>(n) * g * g);
        for (std::int64_t t = 0; t < n; ++t) {
          std::optional<Vec2> p;
          const bool ok = valid == cols.end() || valid->second.at(t) != 0.0;
          if (ok && std::isfinite(gz.at(t, 0)) && std::isfinite(gz.at(t, 1))) p = Vec2{gz.at(t, 0), gz.at(t, 1)};
          for (float v : gaze_heatmap(p, w, h, g, sigma)) out.push_back(v);
        }
        return out;
      };
      co.extra_features.push_back(std::move(x));
    }
    co.in = o.in;
    co.out = conv;
    co.to = target;
    co.omit_videos = {head};
    co.shard = o.shard;
    if (o.log) co.log = o.log;
    conv_guard.p = conv;
    const auto cs = io::convert_dataset(co);
    summary.videos_converted_copied = cs.videos_copied;
    summary.videos_converted_reencoded = cs.videos_reencoded;
    layout_root = conv;
  }
  const io::LeRobotDataset layout = io::LeRobotDataset::open(layout_root, false);
  const bool v21 = layout.codebase_version() == "v2.1";

  // Where each episode's head frames go, grouped into output video files.
  std::vector<EpisodeVideo> videos;
  for (std::int64_t i = 0; i < layout.num_episodes(); ++i) {
    const std::int64_t ep = layout.episode_index_at(i);
    const auto loc = layout.video_location(ep, head);
    videos.push_back({ep, fs::relative(loc.file, layout_root).generic_string(), loc.from_s});
  }
  std::sort(videos.begin(), videos.end(), [](const EpisodeVideo& a, const EpisodeVideo& b) {
    return std::tie(a.path, a.from_ts) < std::tie(b.path, b.from_ts);
  });
  std::vector<std::string> group_paths;
  std::vector<std::size_t> group_of(videos.size());
  {
    double expect_from = 0.0;
    for (std::size_t i = 0; i < videos.size(); ++i) {
      const std::string& p = videos[i].path;
      if (group_paths.empty() || group_paths.back() != p) {
        group_paths.push_back(p);
        expect_from = 0.0;
      }
      group_of[i] = group_paths.size() - 1;
      // The re-encoded file puts frame k at k / fps: the input must be laid out that way too.
      if (std::abs(videos[i].from_ts - expect_from) > 0.5 / ds.fps())
        throw UserError(o.in.string() + ": episode " + std::to_string(videos[i].episode) + " starts at " +
                        std::to_string(videos[i].from_ts) + " s in " + p + ", expected " + std::to_string(expect_from) +
                        " s (frames not contiguous at 1/fps)");
      expect_from += static_cast<double>(ds.episode(videos[i].episode + first_ep).length) / ds.fps();
    }
  }
  const std::set<std::string> head_files(group_paths.begin(), group_paths.end());

  const fs::path tmp = o.out.string() + ".partial";
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  try {
    // 1. Copy everything that does not change, byte for byte.
    for (const auto& e : fs::recursive_directory_iterator(layout_root)) {
      const fs::path rel = fs::relative(e.path(), layout_root);
      const std::string rs = rel.generic_string();
      if (head_files.count(rs)) continue;
      if (rs == "meta/stats.json" || rs == "meta/gazeprompt_cues.json" || rs == "meta/episodes_stats.jsonl") continue;
      if (rs.rfind("meta/episodes/", 0) == 0 && e.path().extension() == ".parquet") continue;
      if (e.is_directory()) {
        fs::create_directories(tmp / rel);
      } else if (e.is_regular_file()) {
        fs::create_directories((tmp / rel).parent_path());
        fs::copy_file(e.path(), tmp / rel);
        ++summary.files_copied;
      }
    }

    // 2. Decode -> cue + draw -> encode.
    io::VideoOptions vopts;
    vopts.codec = cam->codec == "h264" ? io::VideoCodec::kH264 : io::VideoCodec::kAv1;
    const auto& finfo = ds.features()[head].value("info", nlohmann::json::object());
    if (finfo.contains("video.crf") && finfo["video.crf"].is_number_integer()) vopts.crf = finfo["video.crf"].get<int>();
    if (finfo.contains("video.g") && finfo["video.g"].is_number_integer()) vopts.gop = finfo["video.g"].get<int>();
    if (finfo.contains("video.preset") && finfo["video.preset"].is_number_integer())
      vopts.preset = finfo["video.preset"].get<int>();
    if (finfo.contains("video.pix_fmt") && finfo["video.pix_fmt"].is_string())
      vopts.pix_fmt = finfo["video.pix_fmt"].get<std::string>();
    vopts.threads = o.encoder_threads;

    const std::size_t depth = static_cast<std::size_t>(std::max(1, o.queue_depth));
    BoundedQueue<Frame> decoded(depth), drawn(depth);
    std::exception_ptr decode_error, encode_error;
    std::int64_t total_frames = 0;
    for (const auto& v : videos) total_frames += ds.episode(v.episode + first_ep).length;

    std::thread decoder([&] {
      try {
        for (std::size_t i = 0; i < videos.size(); ++i) {
          auto reader = ds.open_video(videos[i].episode + first_ep, head);
          std::int64_t k = 0;
          ImageRGB8 img;
          while (reader->next(img)) {
            if (!decoded.push({group_of[i], videos[i].episode, k++, std::move(img)})) return;
            img = ImageRGB8();
          }
          if (k != ds.episode(videos[i].episode + first_ep).length)
            throw UserError(o.in.string() + ": episode " + std::to_string(videos[i].episode + first_ep) + " has " +
                            std::to_string(k) + " head frames, meta says " +
                            std::to_string(ds.episode(videos[i].episode + first_ep).length));
        }
      } catch (...) {
        decode_error = std::current_exception();
      }
      decoded.close();
    });
    std::thread encoder([&] {
      try {
        std::unique_ptr<io::VideoEncoder> enc;
        std::size_t current = static_cast<std::size_t>(-1);
        while (auto f = drawn.pop()) {
          if (f->group != current) {
            if (enc) enc->finish();
            current = f->group;
            const fs::path p = tmp / group_paths[current];
            fs::create_directories(p.parent_path());
            enc = std::make_unique<io::VideoEncoder>(p, f->image.width, f->image.height, ds.fps(), vopts);
            if (summary.encoder.empty()) summary.encoder = enc->encoder_name();
            ++summary.videos_encoded;
          }
          enc->add_frame(f->image.view());
        }
        if (enc) enc->finish();
      } catch (...) {
        encode_error = std::current_exception();
        drawn.close();
        decoded.close();
      }
    });

    nlohmann::json cue_episodes = nlohmann::json::array();
    std::map<std::int64_t, io::ImageHistogram> hists;
    std::map<std::int64_t, std::size_t> cue_slot;
    std::unique_ptr<CueSource> source;
    io::Column timestamps, gaze, gaze_valid;
    bool has_valid = false;
    std::int64_t current_episode = -1;
    auto last_print = std::chrono::steady_clock::now();
    try {
      while (auto f = decoded.pop()) {
        if (f->episode != current_episode) {
          current_episode = f->episode;
          timestamps = ds.read_column(current_episode + first_ep, "timestamp");
          if (o.cue == "gaze") {
            gaze = ds.read_column(current_episode + first_ep, "observation.gaze");
            has_valid = ds.has_feature("observation.gaze_valid");
            if (has_valid) gaze_valid = ds.read_column(current_episode + first_ep, "observation.gaze_valid");
          } else {
            CueOptions co;
            co.seed = o.seed + static_cast<unsigned long long>(current_episode + first_ep);
            co.horizon_s = o.horizon_s;
            source = make_position_cue(o.cue, co);
          }
          cue_slot[current_episode] = cue_episodes.size();
          cue_episodes.push_back({{"episode_index", current_episode}, {"points", nlohmann::json::array()}});
          ++summary.episodes;
        }
        std::optional<Vec2> point;
        if (o.cue == "gaze") {
          if (has_valid && gaze_valid.at(f->index) == 0.0) {
            ++summary.invalid_gaze;
          } else {
            point = Vec2{gaze.at(f->index, 0), gaze.at(f->index, 1)};
          }
        } else {
          point = source->next(f->image.view(), timestamps.at(f->index)).point;
          if (!point && o.cue != "none") ++summary.no_cue;
        }
        if (point) {
          if (draw_crosshair(f->image.view(), *point)) {
            ++summary.drawn;
          } else {
            ++summary.outside;
          }
        }
        cue_episodes[cue_slot[current_episode]]["points"].push_back(point_json(point));
        hists[current_episode].add(f->image.view());
        ++summary.frames;
        if (o.progress) {
          const auto now = std::chrono::steady_clock::now();
          if (now - last_print > std::chrono::milliseconds(250) || summary.frames == total_frames) {
            last_print = now;
            const double s = std::chrono::duration<double>(now - t0).count();
            const int bar = static_cast<int>(30.0 * summary.frames / std::max<std::int64_t>(1, total_frames));
            std::fprintf(stderr, "\rexport [%-30s] %lld/%lld frames  %.1f fps", std::string(bar, '#').c_str(),
                         static_cast<long long>(summary.frames), static_cast<long long>(total_frames),
                         summary.frames / std::max(1e-9, s));
          }
        }
        if (!drawn.push(std::move(*f))) break;
      }
    } catch (...) {
      decoded.close();
      drawn.close();
      decoder.join();
      encoder.join();
      throw;
    }
    drawn.close();
    decoder.join();
    encoder.join();
    if (o.progress) std::fprintf(stderr, "\n");
    if (decode_error) std::rethrow_exception(decode_error);
    if (encode_error) std::rethrow_exception(encode_error);
    if (summary.frames != total_frames)
      throw UserError(o.in.string() + ": exported " + std::to_string(summary.frames) + " of " +
                      std::to_string(total_frames) + " head frames");

    // 3. Stats of the changed camera: meta/episodes columns (v3.0) or meta/episodes_stats.jsonl
    // (v2.1), and meta/stats.json where the layout has one.
    const std::array<const char*, 9> changed = {"min", "max", "mean", "std", "q01", "q10", "q50", "q90", "q99"};
    if (v21) {
      const fs::path sp = layout_root / "meta" / "episodes_stats.jsonl";
      std::ifstream in(sp);
      std::string line, text;
      int line_no = 0;
      while (std::getline(in, line)) {
        ++line_no;
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        nlohmann::ordered_json j;
        try {
          j = nlohmann::ordered_json::parse(line);
        } catch (const nlohmann::json::exception& e) {
          throw UserError(sp.string() + ":" + std::to_string(line_no) + ": malformed JSON line: " + e.what());
        }
        const auto ep = j.at("episode_index").get<std::int64_t>();
        const nlohmann::json s = hists.at(ep).stats_json();
        nlohmann::ordered_json entry = nlohmann::ordered_json::object();
        for (const char* k : {"min", "max", "mean", "std", "count"}) entry[k] = nlohmann::ordered_json::parse(s[k].dump());
        j["stats"][head] = entry;
        text += io::jsonl_line(j) + "\n";
      }
      detail::write_text_atomic(tmp / "meta" / "episodes_stats.jsonl", text);
    }
    for (const fs::path& f : v21 ? std::vector<fs::path>{} : episode_meta_files(layout_root)) {
      auto t = read_parquet(f);
      const auto ep = numeric_column(*t, "episode_index", f.string());
      for (const char* stat : changed) {
        const std::string name = "stats/" + head + "/" + stat;
        const int idx = t->schema()->GetFieldIndex(name);
        if (idx < 0) continue;
        std::unique_ptr<arrow::ArrayBuilder> b;
        b = arrow_value(arrow::MakeBuilder(t->schema()->field(idx)->type(), arrow::default_memory_pool()), name);
        for (double e : ep) append_json(b.get(), hists.at(static_cast<std::int64_t>(e)).stats_json()[stat], f.string() + ": " + name);
        std::shared_ptr<arrow::Array> arr;
        arrow_ok(b->Finish(&arr), name);
        t = arrow_value(t->SetColumn(idx, t->schema()->field(idx), std::make_shared<arrow::ChunkedArray>(arr)), name);
      }
      const fs::path dst = tmp / fs::relative(f, layout_root);
      fs::create_directories(dst.parent_path());
      write_parquet(dst, *t);
    }
    if (!v21 || fs::exists(layout_root / "meta" / "stats.json")) {
      const fs::path sp = layout_root / "meta" / "stats.json";
      nlohmann::ordered_json stats = nlohmann::ordered_json::object();
      if (fs::exists(sp)) {
        std::ifstream in(sp);
        stats = nlohmann::ordered_json::parse(in);
      }
      io::ImageHistogram total;
      for (const auto& [e, h] : hists) total.merge(h);
      const nlohmann::json s = total.stats_json();
      auto& entry = stats[head];
      for (const char* stat : changed) entry[stat] = s[stat];
      if (!entry.contains("count")) entry["count"] = nlohmann::json::array({summary.frames});
      detail::write_text_atomic(tmp / "meta" / "stats.json", stats.dump(4) + "\n");
    }

    // 4. The cue sidecar.
    nlohmann::json side = {{"format", "gazeprompt-cues"},
                           {"version", 1},
                           {"cue", o.cue},
                           {"head_key", head},
                           {"source", fs::absolute(o.in).lexically_normal().string()},
                           {"seed", o.seed},
                           {"horizon_s", o.horizon_s},
                           {"seed_rule", "random: seed + episode_index"},
                           {"summary",
                            {{"frames", summary.frames},
                             {"drawn", summary.drawn},
                             {"invalid_gaze", summary.invalid_gaze},
                             {"no_cue", summary.no_cue},
                             {"outside", summary.outside}}},
                           {"episodes", cue_episodes}};
    detail::write_text_atomic(tmp / "meta" / "gazeprompt_cues.json", side.dump() + "\n");

    std::error_code ec;
    if (fs::exists(o.out)) throw UserError(o.out.string() + ": appeared while exporting; not replaced");
    fs::rename(tmp, o.out, ec);
    if (ec) throw UserError(o.out.string() + ": cannot move the export into place: " + ec.message());
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

std::vector<float> gaze_heatmap(std::optional<Vec2> gaze_px, int image_width, int image_height, int grid, double sigma) {
  if (!gaze_px) return std::vector<float>(static_cast<std::size_t>(grid) * grid, 0.0f);
  const Vec2 c{gaze_px->x * grid / image_width, gaze_px->y * grid / image_height};
  return gaussian_target(c, sigma, grid, grid);
}

CueSidecar read_cue_sidecar(const fs::path& dataset) {
  const fs::path p = dataset / "meta" / "gazeprompt_cues.json";
  const nlohmann::json j = detail::read_json_file(p);
  if (j.value("format", "") != "gazeprompt-cues") throw UserError(p.string() + ": field 'format' must be gazeprompt-cues");
  CueSidecar s;
  s.cue = detail::field(j, "cue", p.string()).get<std::string>();
  s.head_key = detail::field(j, "head_key", p.string()).get<std::string>();
  s.source = detail::field(j, "source", p.string()).get<std::string>();
  s.seed = j.value("seed", 0ULL);
  s.horizon_s = j.value("horizon_s", 0.541);
  for (const auto& e : detail::field(j, "episodes", p.string())) {
    s.episode_index.push_back(e.at("episode_index").get<std::int64_t>());
    std::vector<std::optional<Vec2>> pts;
    for (const auto& q : e.at("points")) {
      if (q.is_null()) pts.emplace_back();
      else pts.push_back(Vec2{q.at(0).get<double>(), q.at(1).get<double>()});
    }
    s.points.push_back(std::move(pts));
  }
  return s;
}

}  // namespace gp::prompt
