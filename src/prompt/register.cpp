#include "prompt/register.h"

#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "io/merge.h"
#include "io/video.h"
#include "prompt/calibration.h"
#include "prompt/image_ops.h"

namespace gp::prompt {

namespace fs = std::filesystem;

namespace {

constexpr double kPaperWidth = 2160.0;

io::CameraInfo probe_camera(const std::string& key, const fs::path& video) {
  const io::VideoProbe p = io::probe_video(video);
  return {key, p.width, p.height, ""};
}

}  // namespace

KalmanConfig gaze_kalman_defaults() {
  KalmanConfig k;
  k.r_x = k.r_y = 400.0;
  k.sigma_a = 8000.0;
  k.gate_px = 540.0;
  k.max_coast = 12;
  k.init_pos_var = 400.0;
  return k;
}

std::vector<std::optional<Vec2>> register_episode_gaze(const Calibration& c,
                                                       const std::vector<RawGazeSample>& gaze,
                                                       std::map<std::string, std::int64_t>* failures) {
  std::vector<std::optional<Vec2>> out(gaze.size());
  for (std::size_t i = 0; i < gaze.size(); ++i) {
    if (!gaze[i].valid) {
      if (failures) ++(*failures)["invalid_sample"];
      continue;
    }
    const Registration reg = register_gaze(c, gaze[i].ray);
    if (reg.status == RegistrationStatus::kOk) {
      out[i] = reg.view;
    } else if (failures) {
      ++(*failures)[to_string(reg.status)];
    }
  }
  return out;
}

RegisterSummary register_recording(const RegisterOptions& options) {
  RawRecording rec = open_raw_recording(options.recording);
  const auto recorded = static_cast<std::int64_t>(rec.episodes.size());
  if (!options.shard.whole()) {
    if (options.shard.begin(recorded) == options.shard.end(recorded))
      throw UserError("--shard " + options.shard.to_string() + ": selects none of the " +
                      std::to_string(recorded) + " episodes of " + options.recording.string());
    rec.episodes = {rec.episodes.begin() + options.shard.begin(recorded),
                    rec.episodes.begin() + options.shard.end(recorded)};
  }
  const fs::path calib_path = options.calibration.empty() ? rec.root / rec.calibration : options.calibration;
  const Calibration calib = load_calibration(calib_path);
  if (calib.view_width % 2 || calib.view_height % 2)
    throw UserError(calib_path.string() + ": field 'view' must have even width and height (yuv420p video)");
  if (fs::exists(options.out)) throw UserError(options.out.string() + ": already exists; not overwritten");

  // Check every head video's frame size before any encoder exists (failing early also keeps
  // clear of an SVT-AV1 teardown hang for encoders that never received a frame).
  for (const RawEpisode& e : rec.episodes) {
    const io::VideoProbe p = io::probe_video(rec.head_video(e));
    if (p.width != calib.raw_width || p.height != calib.raw_height)
      throw UserError(rec.head_video(e).string() + ": frames are " + std::to_string(p.width) + "x" +
                      std::to_string(p.height) + ", calibration " + calib_path.string() + " says raw " +
                      std::to_string(calib.raw_width) + "x" + std::to_string(calib.raw_height));
  }

  io::DatasetSpec spec;
  spec.codebase_version = options.format;
  spec.fps = rec.fps;
  spec.robot_type = rec.robot_type;
  spec.video = options.video;
  if (rec.state_dim > 0)
    spec.features.push_back({"observation.state", "float32", rec.state_dim, rec.state_names});
  if (rec.action_dim > 0) spec.features.push_back({"action", "float32", rec.action_dim, rec.action_names});
  spec.features.push_back({"observation.gaze", "float32", 2, nlohmann::json::array({"x", "y"})});
  spec.features.push_back({"observation.gaze_valid", "bool", 1, nullptr});
  const std::string head_key = "observation.images." + rec.head_camera;
  spec.cameras.push_back({head_key, calib.view_width, calib.view_height, ""});
  for (const auto& w : rec.wrist_cameras)
    spec.cameras.push_back(probe_camera("observation.images." + w, rec.wrist_video(rec.episodes.front(), w)));

  const double to_paper = kPaperWidth / calib.view_width;
  KalmanConfig kcfg = options.kalman;
  RegisterSummary summary;
  nlohmann::json episodes_report = nlohmann::json::array();
  // Read, register and filter every episode's streams first: bad input fails before any
  // output exists.
  struct Prepared {
    std::vector<RawRobotSample> robot;
    std::map<std::string, std::int64_t> failures;
    FilteredTrace trace;
  };
  std::vector<Prepared> prepared;
  for (const RawEpisode& e : rec.episodes) {
    Prepared p;
    const auto gaze = read_gaze(rec, e);
    p.robot = read_robot(rec, e);
    const auto registered = register_episode_gaze(calib, gaze, &p.failures);
    std::vector<double> t(gaze.size());
    std::vector<std::optional<Vec2>> z(gaze.size());
    for (std::size_t i = 0; i < gaze.size(); ++i) {
      t[i] = gaze[i].t_s;
      if (registered[i]) z[i] = Vec2{registered[i]->x * to_paper, registered[i]->y * to_paper};
    }
    const Vec2 centre{kPaperWidth / 2, kPaperWidth / 2 * calib.view_height / calib.view_width};
    p.trace = filter_trace(t, z, options.filter, kcfg, centre);
    prepared.push_back(std::move(p));
  }

  io::LeRobotWriter writer(options.out, spec);
  ImageRGB8 raw, view;
  std::vector<ImageRGB8> wrist_frames(rec.wrist_cameras.size());
  for (std::size_t ei = 0; ei < rec.episodes.size(); ++ei) {
    const RawEpisode& e = rec.episodes[ei];
    const auto& robot = prepared[ei].robot;
    const auto& failures = prepared[ei].failures;
    const FilteredTrace& trace = prepared[ei].trace;

    io::VideoDecoder head(rec.head_video(e));
    std::vector<std::unique_ptr<io::VideoDecoder>> wrists;
    for (const auto& w : rec.wrist_cameras)
      wrists.push_back(std::make_unique<io::VideoDecoder>(rec.wrist_video(e, w)));
    std::int64_t registered_count = 0;
    for (std::int64_t i = 0; i < e.frames; ++i) {
      if (!head.next(raw))
        throw UserError(rec.head_video(e).string() + ": has " + std::to_string(i) +
                        " frames, recording.json says " + std::to_string(e.frames));
      if (raw.width != calib.raw_width || raw.height != calib.raw_height)
        throw UserError(rec.head_video(e).string() + ": frames are " + std::to_string(raw.width) + "x" +
                        std::to_string(raw.height) + ", calibration raw is " +
                        std::to_string(calib.raw_width) + "x" + std::to_string(calib.raw_height));
      crop_view_from_raw(calib, raw.view(), view);
      io::FrameData f;
      if (rec.state_dim > 0) f.values["observation.state"] = robot[i].state;
      if (rec.action_dim > 0) f.values["action"] = robot[i].action;
      f.values["observation.gaze"] = {trace.position[i].x / to_paper, trace.position[i].y / to_paper};
      f.values["observation.gaze_valid"] = {trace.measured[i] ? 1.0 : 0.0};
      registered_count += trace.measured[i] ? 1 : 0;
      f.images[head_key] = view.view();
      for (std::size_t w = 0; w < wrists.size(); ++w) {
        if (!wrists[w]->next(wrist_frames[w]))
          throw UserError(wrists[w]->path().string() + ": has " + std::to_string(i) +
                          " frames, recording.json says " + std::to_string(e.frames));
        f.images["observation.images." + rec.wrist_cameras[w]] = wrist_frames[w].view();
      }
      writer.add_frame(f);
    }
    writer.save_episode(e.task);
    summary.frames += e.frames;
    summary.registered += registered_count;
    summary.rejected += trace.rejected;
    summary.lost += trace.lost;
    for (const auto& [k, v] : failures) summary.failures[k] += v;
    episodes_report.push_back({{"episode_index", ei},
                               {"source", e.dir},
                               {"frames", e.frames},
                               {"registered", registered_count},
                               {"failures", failures},
                               {"filter_rejected", trace.rejected},
                               {"filter_lost", trace.lost}});
    ++summary.episodes;
    if (options.progress) std::fprintf(stderr, "\rregister: episode %zu/%zu", ei + 1, rec.episodes.size());
  }
  if (options.progress) std::fprintf(stderr, "\n");
  writer.add_meta_file("gazeprompt_registration.json",
                       {{"recording", fs::absolute(options.recording).string()},
                        {"calibration", calibration_to_json(calib)},
                        {"filter", to_string(options.filter)},
                        {"kalman_2160px",
                         {{"r_x", kcfg.r_x},
                          {"r_y", kcfg.r_y},
                          {"sigma_a", kcfg.sigma_a},
                          {"gate_px", kcfg.gate_px},
                          {"max_coast", kcfg.max_coast}}},
                        {"episodes", episodes_report}});
  if (!options.shard.whole())
    writer.add_meta_file(io::kShardManifest, io::shard_manifest(options.shard, options.recording, recorded));
  writer.finalize();
  return summary;
}

}  // namespace gp::prompt
