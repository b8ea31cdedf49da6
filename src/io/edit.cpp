#include "io/edit.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "io/image_stats.h"
#include "io/lerobot.h"
#include "io/lerobot_meta.h"
#include "io/parquet_util.h"
#include "io/video.h"

namespace gp::io {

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

using detail::check;

// Appends a JSON value to a builder of a (nested) list / floating / integer type.
void append_json(arrow::ArrayBuilder* b, const nlohmann::json& v, const std::string& what) {
  switch (b->type()->id()) {
    case arrow::Type::LIST: {
      auto* lb = static_cast<arrow::ListBuilder*>(b);
      check(lb->Append(), what);
      for (const auto& x : v) append_json(lb->value_builder(), x, what);
      return;
    }
    case arrow::Type::LARGE_LIST: {
      auto* lb = static_cast<arrow::LargeListBuilder*>(b);
      check(lb->Append(), what);
      for (const auto& x : v) append_json(lb->value_builder(), x, what);
      return;
    }
    case arrow::Type::FIXED_SIZE_LIST: {
      auto* lb = static_cast<arrow::FixedSizeListBuilder*>(b);
      check(lb->Append(), what);
      for (const auto& x : v) append_json(lb->value_builder(), x, what);
      return;
    }
    case arrow::Type::DOUBLE:
      check(static_cast<arrow::DoubleBuilder*>(b)->Append(v.get<double>()), what);
      return;
    case arrow::Type::FLOAT:
      check(static_cast<arrow::FloatBuilder*>(b)->Append(v.get<float>()), what);
      return;
    case arrow::Type::INT64:
      check(static_cast<arrow::Int64Builder*>(b)->Append(
                static_cast<std::int64_t>(std::lround(v.get<double>()))),
            what);
      return;
    default:
      throw UserError(what + ": unsupported stats column type " + b->type()->ToString());
  }
}

struct EpisodeVideo {
  std::int64_t episode = 0;
  std::string path;  // the camera's MP4, relative to the dataset root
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

struct Frame {
  std::size_t group = 0;  // output video file
  std::int64_t episode = 0;
  std::int64_t index = 0;  // frame within the episode
  ImageRGB8 image;
};

VideoOptions source_video_options(const LeRobotDataset& ds, const CameraInfo& cam, int threads) {
  VideoOptions v;
  v.codec = cam.codec == "h264" ? VideoCodec::kH264 : VideoCodec::kAv1;
  const auto& info = ds.features()[cam.key].value("info", nlohmann::json::object());
  if (info.contains("video.crf") && info["video.crf"].is_number_integer())
    v.crf = info["video.crf"].get<int>();
  if (info.contains("video.g") && info["video.g"].is_number_integer()) v.gop = info["video.g"].get<int>();
  if (info.contains("video.preset") && info["video.preset"].is_number_integer())
    v.preset = info["video.preset"].get<int>();
  if (info.contains("video.pix_fmt") && info["video.pix_fmt"].is_string())
    v.pix_fmt = info["video.pix_fmt"].get<std::string>();
  v.threads = threads;
  return v;
}

// Rewrites the camera's stats from the new frames' histograms into `staging`.
void write_camera_stats(const fs::path& layout_root, const fs::path& staging, bool v21,
                        const std::string& camera, const std::map<std::int64_t, ImageHistogram>& hists,
                        std::int64_t frames) {
  const std::array<const char*, 9> changed = {"min", "max", "mean", "std", "q01", "q10", "q50", "q90", "q99"};
  if (v21) {
    const fs::path sp = layout_root / "meta" / "episodes_stats.jsonl";
    std::string text;
    for (auto& j : read_jsonl_file<nlohmann::ordered_json>(sp)) {
      if (!j.contains("episode_index") || !j["episode_index"].is_number_integer())
        throw UserError(sp.string() + ": a line without an integer episode_index");
      const auto ep = j["episode_index"].get<std::int64_t>();
      const auto h = hists.find(ep);
      if (h == hists.end())
        throw UserError(sp.string() + ": episode " + std::to_string(ep) + " has no frames");
      const nlohmann::json s = h->second.stats_json();
      nlohmann::ordered_json entry = nlohmann::ordered_json::object();
      for (const char* k : {"min", "max", "mean", "std", "count"})
        entry[k] = nlohmann::ordered_json::parse(s[k].dump());
      j["stats"][camera] = entry;
      text += jsonl_line(j) + "\n";
    }
    write_text_atomic(staging / "meta" / "episodes_stats.jsonl", text);
  }
  for (const fs::path& f : v21 ? std::vector<fs::path>{} : episode_meta_files(layout_root)) {
    auto t = check(detail::ParquetFile(f).read()->CombineChunks(), f.string());
    std::vector<double> ep;
    detail::append_numeric(*t->GetColumnByName("episode_index"), 1, f.string() + ": episode_index", ep);
    for (const char* stat : changed) {
      const std::string name = "stats/" + camera + "/" + stat;
      const int idx = t->schema()->GetFieldIndex(name);
      if (idx < 0) continue;
      std::unique_ptr<arrow::ArrayBuilder> b =
          check(arrow::MakeBuilder(t->schema()->field(idx)->type(), arrow::default_memory_pool()), name);
      for (double e : ep) {
        const auto h = hists.find(static_cast<std::int64_t>(e));
        if (h == hists.end())
          throw UserError(f.string() + ": episode " + std::to_string(e) + " has no frames");
        append_json(b.get(), h->second.stats_json()[stat], f.string() + ": " + name);
      }
      std::shared_ptr<arrow::Array> arr;
      check(b->Finish(&arr), name);
      t = check(t->SetColumn(idx, t->schema()->field(idx), std::make_shared<arrow::ChunkedArray>(arr)), name);
    }
    const fs::path dst = staging / fs::relative(f, layout_root);
    fs::create_directories(dst.parent_path());
    detail::write_table(dst, *t, std::max<std::int64_t>(1, t->num_rows()));
  }
  if (!v21 || fs::exists(layout_root / "meta" / "stats.json")) {
    const fs::path sp = layout_root / "meta" / "stats.json";
    nlohmann::ordered_json stats = nlohmann::ordered_json::object();
    if (fs::exists(sp)) stats = read_json_file<nlohmann::ordered_json>(sp);
    ImageHistogram total;
    for (const auto& [e, h] : hists) total.merge(h);
    const nlohmann::json s = total.stats_json();
    auto& entry = stats[camera];
    for (const char* stat : changed) entry[stat] = s[stat];
    if (!entry.contains("count")) entry["count"] = nlohmann::json::array({frames});
    write_json_atomic(staging / "meta" / "stats.json", stats, 4);
  }
}

}  // namespace

std::string pick_camera(const LeRobotDataset& ds, const std::string& requested) {
  std::string key = requested;
  if (key.empty()) {
    for (const auto& c : ds.cameras())
      if (c.key == "observation.images.cam_high") key = c.key;
    if (key.empty() && !ds.cameras().empty()) key = ds.cameras().front().key;
  }
  for (const auto& c : ds.cameras())
    if (c.key == key) return key;
  throw UserError(ds.root().string() + ": no video feature '" + key + "'");
}

CameraEditSummary rewrite_camera(const CameraEditOptions& o, const FrameEditFn& fn) {
  const auto t0 = std::chrono::steady_clock::now();
  const LeRobotDataset ds = LeRobotDataset::open(o.in);
  if (fs::exists(o.out)) throw UserError(o.out.string() + ": already exists; not overwritten");
  if (fs::weakly_canonical(o.in) == fs::weakly_canonical(o.out))
    throw UserError(o.out.string() + ": must differ from the input");
  CameraEditSummary summary;
  const std::string head = pick_camera(ds, o.camera);
  const CameraInfo* cam = nullptr;
  for (const auto& c : ds.cameras())
    if (c.key == head) cam = &c;
  summary.camera = head;

  // The copy source: the input itself, or the input converted without the camera's videos.
  const std::string target = o.format.empty() ? ds.codebase_version() : parse_codebase_version(o.format);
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
  // A shard's layout is the converted shard: its episode e is the input's episode e + first_ep.
  const std::int64_t first_ep = o.shard.begin(ds.num_episodes());
  if (target != ds.codebase_version() || !o.extra_features.empty() || !o.shard.whole()) {
    ConvertOptions co;
    co.in = o.in;
    co.out = conv;
    co.to = target;
    co.omit_videos = {head};
    co.extra_features = o.extra_features;
    co.shard = o.shard;
    if (o.log) co.log = o.log;
    conv_guard.p = conv;
    const auto cs = convert_dataset(co);
    summary.videos_converted_copied = cs.videos_copied;
    summary.videos_converted_reencoded = cs.videos_reencoded;
    layout_root = conv;
  }
  const LeRobotDataset layout = LeRobotDataset::open(layout_root, false);
  const bool v21 = layout.codebase_version() == "v2.1";

  // Where each episode's frames go, grouped into output video files.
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
                        std::to_string(videos[i].from_ts) + " s in " + p + ", expected " +
                        std::to_string(expect_from) + " s (frames not contiguous at 1/fps)");
      expect_from += static_cast<double>(ds.episode(videos[i].episode + first_ep).length) / ds.fps();
    }
  }
  std::set<std::string> skip(group_paths.begin(), group_paths.end());
  skip.insert(o.replaced_files.begin(), o.replaced_files.end());
  skip.insert({"meta/stats.json", "meta/episodes_stats.jsonl"});

  remove_stale_temps(o.out);
  write_atomic(o.out, [&](const fs::path& tmp) {
    fs::create_directories(tmp);
    // 1. Copy everything that does not change, byte for byte.
    for (const auto& e : fs::recursive_directory_iterator(layout_root)) {
      const fs::path rel = fs::relative(e.path(), layout_root);
      const std::string rs = rel.generic_string();
      if (skip.count(rs)) continue;
      if (rs.rfind("meta/episodes/", 0) == 0 && e.path().extension() == ".parquet") continue;
      if (e.is_directory()) {
        fs::create_directories(tmp / rel);
      } else if (e.is_regular_file()) {
        fs::create_directories((tmp / rel).parent_path());
        fs::copy_file(e.path(), tmp / rel);
        ++summary.files_copied;
      }
    }

    // 2. Decode -> fn -> encode.
    const VideoOptions vopts = source_video_options(ds, *cam, o.encoder_threads);
    const std::size_t depth = static_cast<std::size_t>(std::max(1, o.queue_depth));
    BoundedQueue<Frame> decoded(depth), edited(depth);
    std::exception_ptr decode_error, encode_error;
    std::int64_t total_frames = 0;
    for (const auto& v : videos) total_frames += ds.episode(v.episode + first_ep).length;

    std::thread decoder([&] {
      try {
        for (std::size_t i = 0; i < videos.size(); ++i) {
          const std::int64_t source = videos[i].episode + first_ep;
          auto reader = ds.open_video(source, head);
          std::int64_t k = 0;
          ImageRGB8 img;
          while (reader->next(img)) {
            if (!decoded.push({group_of[i], videos[i].episode, k++, std::move(img)})) return;
            img = ImageRGB8();
          }
          if (k != ds.episode(source).length)
            throw UserError(o.in.string() + ": episode " + std::to_string(source) + " has " +
                            std::to_string(k) + " frames of " + head + ", meta says " +
                            std::to_string(ds.episode(source).length));
        }
      } catch (...) {
        decode_error = std::current_exception();
      }
      decoded.close();
    });
    std::thread encoder([&] {
      try {
        std::unique_ptr<VideoEncoder> enc;
        std::size_t current = static_cast<std::size_t>(-1);
        while (auto f = edited.pop()) {
          if (f->group != current) {
            if (enc) enc->finish();
            current = f->group;
            const fs::path p = tmp / group_paths[current];
            fs::create_directories(p.parent_path());
            enc = std::make_unique<VideoEncoder>(p, f->image.width, f->image.height, ds.fps(), vopts);
            if (summary.encoder.empty()) summary.encoder = enc->encoder_name();
            ++summary.videos_encoded;
          }
          enc->add_frame(f->image.view());
        }
        if (enc) enc->finish();
      } catch (...) {
        encode_error = std::current_exception();
        edited.close();
        decoded.close();
      }
    });

    std::map<std::int64_t, ImageHistogram> hists;
    Column timestamps;
    std::int64_t current_episode = -1;
    try {
      while (auto f = decoded.pop()) {
        if (f->episode != current_episode) {
          current_episode = f->episode;
          timestamps = ds.read_column(current_episode + first_ep, "timestamp");
          ++summary.episodes;
        }
        fn(EditFrame{f->episode, f->episode + first_ep, f->index, timestamps.at(f->index), f->image.view()});
        hists[current_episode].add(f->image.view());
        ++summary.frames;
        if (o.progress) o.progress(summary.frames, total_frames);
        if (!edited.push(std::move(*f))) break;
      }
    } catch (...) {
      decoded.close();
      edited.close();
      decoder.join();
      encoder.join();
      throw;
    }
    edited.close();
    decoder.join();
    encoder.join();
    if (decode_error) std::rethrow_exception(decode_error);
    if (encode_error) std::rethrow_exception(encode_error);
    if (summary.frames != total_frames)
      throw UserError(o.in.string() + ": edited " + std::to_string(summary.frames) + " of " +
                      std::to_string(total_frames) + " frames of " + head);

    // 3. The camera's stats, then the caller's files.
    write_camera_stats(layout_root, tmp, v21, head, hists, summary.frames);
    if (o.before_commit) o.before_commit(tmp);
    if (fs::exists(o.out)) throw UserError(o.out.string() + ": appeared while writing; not replaced");
  });
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace gp::io
