#include "prompt/export.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "core/cue_stream.h"
#include "core/error.h"
#include "core/heatmap.h"
#include "core/json_file.h"
#include "core/progress.h"
#include "io/edit.h"
#include "io/lerobot.h"

namespace gp::prompt {

namespace fs = std::filesystem;

namespace {

nlohmann::json point_json(const std::optional<Vec2>& p) {
  if (!p) return nullptr;
  return nlohmann::json::array({p->x, p->y});
}

}  // namespace

const std::vector<std::string>& export_cue_names() {
  static const std::vector<std::string> names = {"gaze", "kalman-future", "current", "random", "none"};
  return names;
}

std::vector<std::optional<Vec2>> recorded_gaze(const io::LeRobotDataset& ds, std::int64_t episode) {
  if (!ds.has_feature("observation.gaze"))
    throw UserError(ds.root().string() + ": no observation.gaze feature (a recorded gaze is needed)");
  const io::Column g = ds.read_column(episode, "observation.gaze");
  const bool has_valid = ds.has_feature("observation.gaze_valid");
  const io::Column v = has_valid ? ds.read_column(episode, "observation.gaze_valid") : io::Column{};
  const std::int64_t n = static_cast<std::int64_t>(g.values.size()) / std::max<std::int64_t>(1, g.dim);
  std::vector<std::optional<Vec2>> out(static_cast<std::size_t>(n));
  for (std::int64_t i = 0; i < n; ++i)
    if (!has_valid || v.at(i) != 0.0) out[static_cast<std::size_t>(i)] = Vec2{g.at(i, 0), g.at(i, 1)};
  return out;
}

std::unique_ptr<CueSource> export_cue_source(const io::LeRobotDataset& ds, std::int64_t episode,
                                             const std::string& cue, unsigned long long seed,
                                             double horizon_s) {
  if (cue == "gaze") return make_recorded_cue(recorded_gaze(ds, episode));
  CueOptions co;
  co.seed = seed + static_cast<unsigned long long>(episode);
  co.horizon_s = horizon_s;
  return make_position_cue(cue, co);
}

ExportSummary export_dataset(const ExportOptions& o) {
  if (std::find(export_cue_names().begin(), export_cue_names().end(), o.cue) == export_cue_names().end())
    throw UserError("--cue: expected gaze, kalman-future, current, random or none, got '" + o.cue + "'");
  const io::LeRobotDataset ds = io::LeRobotDataset::open(o.in);
  if (fs::exists(o.out)) throw UserError(o.out.string() + ": already exists; not overwritten");
  if (fs::weakly_canonical(o.in) == fs::weakly_canonical(o.out))
    throw UserError("--out must differ from --dataset");
  std::string head;
  try {
    head = io::pick_camera(ds, o.head_key);
  } catch (const UserError& e) {
    throw UserError(std::string(e.what()) + " (--head-key)");
  }
  if (o.cue == "gaze" && !ds.has_feature("observation.gaze"))
    throw UserError(o.in.string() + ": --cue gaze needs the observation.gaze feature");
  if (o.aux_grid != 0 && (o.aux_grid < 1 || o.aux_grid > 256))
    throw UserError("--aux-targets: grid must be in [1, 256], got " + std::to_string(o.aux_grid));
  if (o.aux_grid > 0 && !(o.aux_sigma > 0))
    throw UserError("--aux-sigma must be positive, got " + std::to_string(o.aux_sigma));
  if (o.aux_grid > 0 && !ds.has_feature("observation.gaze"))
    throw UserError(o.in.string() + ": --aux-targets needs the observation.gaze feature");

  io::CameraEditOptions eo;
  eo.in = o.in;
  eo.out = o.out;
  eo.camera = head;
  eo.format = o.format;
  eo.queue_depth = o.queue_depth;
  eo.encoder_threads = o.encoder_threads;
  eo.log = o.log;
  eo.replaced_files = {"meta/gazeprompt_cues.json"};
  eo.shard = o.shard;
  if (o.aux_grid > 0) {
    const io::CameraInfo* cam = nullptr;
    for (const auto& c : ds.cameras())
      if (c.key == head) cam = &c;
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
        if (ok && std::isfinite(gz.at(t, 0)) && std::isfinite(gz.at(t, 1)))
          p = Vec2{gz.at(t, 0), gz.at(t, 1)};
        for (float v : gaze_heatmap(p, w, h, g, sigma)) out.push_back(v);
      }
      return out;
    };
    eo.extra_features.push_back(std::move(x));
  }
  ProgressBar bar(o.progress);
  bool bar_started = false;
  eo.progress = [&](std::int64_t done, std::int64_t total) {
    if (!bar_started) bar.start("export", total);
    bar_started = true;
    bar.update(done);
  };

  ExportSummary summary;
  summary.head_key = head;
  nlohmann::json cue_episodes = nlohmann::json::array();
  std::optional<CueStream> stream;
  std::int64_t current_episode = -1;
  const auto edit = [&](const io::EditFrame& f) {
    if (f.episode != current_episode) {
      current_episode = f.episode;
      stream.emplace(export_cue_source(ds, f.source_episode, o.cue, o.seed, o.horizon_s));
      stream->begin_episode(0.0);
      cue_episodes.push_back({{"episode_index", f.episode}, {"points", nlohmann::json::array()}});
    }
    const CueStream::Step st = stream->step(f.image, f.timestamp);
    const std::optional<Vec2>& point = st.cue.point;
    if (!point && o.cue == "gaze") ++summary.invalid_gaze;
    if (!point && o.cue != "gaze" && o.cue != "none") ++summary.no_cue;
    if (point && st.drawn) ++summary.drawn;
    if (point && !st.drawn) ++summary.outside;
    cue_episodes.back()["points"].push_back(point_json(point));
    ++summary.frames;
  };
  eo.before_commit = [&](const fs::path& staging) {
    const nlohmann::json side = {{"format", "gazeprompt-cues"},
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
    write_text_atomic(staging / "meta" / "gazeprompt_cues.json", side.dump() + "\n");
  };
  const io::CameraEditSummary es = io::rewrite_camera(eo, edit);
  if (bar_started) bar.finish();
  summary.episodes = es.episodes;
  summary.files_copied = es.files_copied;
  summary.videos_encoded = es.videos_encoded;
  summary.videos_converted_copied = es.videos_converted_copied;
  summary.videos_converted_reencoded = es.videos_converted_reencoded;
  summary.encoder = es.encoder;
  summary.seconds = es.seconds;
  return summary;
}

std::vector<float> gaze_heatmap(std::optional<Vec2> gaze_px, int image_width, int image_height, int grid,
                                double sigma) {
  if (!gaze_px) return std::vector<float>(static_cast<std::size_t>(grid) * grid, 0.0f);
  const Vec2 c{gaze_px->x * grid / image_width, gaze_px->y * grid / image_height};
  return gaussian_target(c, sigma, grid, grid);
}

CueSidecar read_cue_sidecar(const fs::path& dataset) {
  const fs::path p = dataset / "meta" / "gazeprompt_cues.json";
  const nlohmann::json j = read_json_file(p);
  if (j.value("format", "") != "gazeprompt-cues")
    throw UserError(p.string() + ": field 'format' must be gazeprompt-cues");
  CueSidecar s;
  s.cue = json_field(j, "cue", p.string()).get<std::string>();
  s.head_key = json_field(j, "head_key", p.string()).get<std::string>();
  s.source = json_field(j, "source", p.string()).get<std::string>();
  s.seed = j.value("seed", 0ULL);
  s.horizon_s = j.value("horizon_s", 0.541);
  for (const auto& e : json_field(j, "episodes", p.string())) {
    s.episode_index.push_back(e.at("episode_index").get<std::int64_t>());
    std::vector<std::optional<Vec2>> pts;
    for (const auto& q : e.at("points")) {
      if (q.is_null())
        pts.emplace_back();
      else
        pts.push_back(Vec2{q.at(0).get<double>(), q.at(1).get<double>()});
    }
    s.points.push_back(std::move(pts));
  }
  return s;
}

}  // namespace gp::prompt
