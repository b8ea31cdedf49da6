#include "prompt/raw_recording.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <numbers>

#include "core/error.h"
#include "core/json_file.h"
#include "io/video.h"
#include "prompt/calibration.h"
#include "prompt/image_ops.h"

namespace gp::prompt {

namespace fs = std::filesystem;

namespace {

constexpr const char* kFormat = "gazeprompt-raw-recording";
constexpr const char* kImagesPrefix = "observation.images.";

std::string short_camera(const std::string& key) {
  return key.rfind(kImagesPrefix, 0) == 0 ? key.substr(std::char_traits<char>::length(kImagesPrefix)) : key;
}

template <class F>
void for_each_line(const fs::path& path, F&& f) {
  std::ifstream in(path);
  if (!in) throw UserError(path.string() + ": cannot open");
  std::string line;
  std::int64_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception& e) {
      throw UserError(path.string() + ":" + std::to_string(n) + ": not valid JSON: " + e.what());
    }
    f(j, path.string() + ":" + std::to_string(n));
  }
}

double finite_number(const nlohmann::json& j, const std::string& name, const std::string& where) {
  const double v = json_number(j, name, where);
  if (!std::isfinite(v)) throw UserError(where + ": field '" + name + "' must be finite");
  return v;
}

Vec3 vec3_field(const nlohmann::json& j, const std::string& name, const std::string& where) {
  const auto& v = json_field(j, name, where);
  if (!v.is_array() || v.size() != 3)
    throw UserError(where + ": field '" + name + "' must be [x, y, z], got " + v.dump());
  Vec3 out;
  double* dst[3] = {&out.x, &out.y, &out.z};
  for (int i = 0; i < 3; ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
      throw UserError(where + ": field '" + name + "' must hold finite numbers, got " + v.dump());
    *dst[i] = v[i].get<double>();
  }
  return out;
}

std::vector<double> number_list(const nlohmann::json& j, const std::string& name, std::size_t dim,
                                const std::string& where) {
  const auto& v = json_field(j, name, where);
  if (!v.is_array() || v.size() != dim)
    throw UserError(where + ": field '" + name + "' must be a list of " + std::to_string(dim) +
                    " numbers, got " + std::to_string(v.is_array() ? v.size() : 0) + " entries");
  std::vector<double> out;
  for (const auto& x : v) {
    if (!x.is_number()) throw UserError(where + ": field '" + name + "' must hold numbers");
    out.push_back(x.get<double>());
  }
  return out;
}

std::string json_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

RawRecording open_raw_recording(const fs::path& root) {
  const fs::path meta = root / "recording.json";
  const nlohmann::json j = read_json_file(meta);
  const std::string src = meta.string();
  if (!j.is_object() || j.value("format", "") != kFormat)
    throw UserError(src + ": field 'format' must be \"" + kFormat + "\"");
  if (j.value("version", 0) != 1)
    throw UserError(src + ": field 'version' must be 1, got " + j.value("version", nlohmann::json()).dump());
  RawRecording r;
  r.root = root;
  r.fps = json_integer(j, "fps", src);
  if (r.fps <= 0) throw UserError(src + ": field 'fps' must be positive, got " + std::to_string(r.fps));
  r.robot_type = j.value("robot_type", "aloha");
  r.calibration = j.value("calibration", "calibration.json");
  r.head_camera = json_field(j, "head_camera", src).get<std::string>();
  for (const auto& w : json_field(j, "wrist_cameras", src)) r.wrist_cameras.push_back(w.get<std::string>());
  r.state_dim = json_integer(j, "state_dim", src);
  r.action_dim = json_integer(j, "action_dim", src);
  r.state_names = j.value("state_names", nlohmann::json());
  r.action_names = j.value("action_names", nlohmann::json());
  const auto& eps = json_field(j, "episodes", src);
  if (!eps.is_array() || eps.empty()) throw UserError(src + ": field 'episodes' must be a non-empty list");
  for (std::size_t i = 0; i < eps.size(); ++i) {
    const std::string where = src + ": episodes[" + std::to_string(i) + "]";
    RawEpisode e;
    e.dir = json_field(eps[i], "dir", where).get<std::string>();
    e.task = json_field(eps[i], "task", where).get<std::string>();
    e.frames = json_integer(eps[i], "frames", where);
    if (e.frames <= 0) throw UserError(where + ": field 'frames' must be positive");
    r.episodes.push_back(e);
  }
  return r;
}

nlohmann::json raw_recording_to_json(const RawRecording& r) {
  nlohmann::json eps = nlohmann::json::array();
  for (const auto& e : r.episodes) eps.push_back({{"dir", e.dir}, {"task", e.task}, {"frames", e.frames}});
  return {{"format", kFormat},
          {"version", 1},
          {"fps", r.fps},
          {"robot_type", r.robot_type},
          {"calibration", r.calibration},
          {"head_camera", r.head_camera},
          {"wrist_cameras", r.wrist_cameras},
          {"state_dim", r.state_dim},
          {"action_dim", r.action_dim},
          {"state_names", r.state_names},
          {"action_names", r.action_names},
          {"episodes", eps}};
}

std::vector<RawGazeSample> read_gaze(const RawRecording& r, const RawEpisode& e) {
  std::vector<RawGazeSample> out;
  for_each_line(r.episode_dir(e) / "gaze.jsonl", [&](const nlohmann::json& j, const std::string& where) {
    RawGazeSample s;
    s.frame = json_integer(j, "frame", where);
    if (s.frame != static_cast<std::int64_t>(out.size()))
      throw UserError(where + ": field 'frame' is " + std::to_string(s.frame) + ", expected " +
                      std::to_string(out.size()));
    s.t_s = finite_number(j, "t", where);
    const auto& valid = json_field(j, "valid", where);
    if (!valid.is_boolean()) throw UserError(where + ": field 'valid' must be true or false");
    s.valid = valid.get<bool>();
    if (s.valid) {
      s.ray.origin = vec3_field(j, "origin", where);
      s.ray.direction = vec3_field(j, "direction", where);
      if (!(norm(s.ray.direction) > 0.0)) throw UserError(where + ": field 'direction' must be non-zero");
    }
    out.push_back(s);
  });
  if (static_cast<std::int64_t>(out.size()) != e.frames)
    throw UserError((r.episode_dir(e) / "gaze.jsonl").string() + ": " + std::to_string(out.size()) +
                    " lines, recording.json says " + std::to_string(e.frames) + " frames");
  return out;
}

std::vector<RawRobotSample> read_robot(const RawRecording& r, const RawEpisode& e) {
  std::vector<RawRobotSample> out;
  for_each_line(r.episode_dir(e) / "robot.jsonl", [&](const nlohmann::json& j, const std::string& where) {
    RawRobotSample s;
    s.frame = json_integer(j, "frame", where);
    if (s.frame != static_cast<std::int64_t>(out.size()))
      throw UserError(where + ": field 'frame' is " + std::to_string(s.frame) + ", expected " +
                      std::to_string(out.size()));
    s.t_s = finite_number(j, "t", where);
    s.state = number_list(j, "state", r.state_dim, where);
    s.action = number_list(j, "action", r.action_dim, where);
    out.push_back(std::move(s));
  });
  if (static_cast<std::int64_t>(out.size()) != e.frames)
    throw UserError((r.episode_dir(e) / "robot.jsonl").string() + ": " + std::to_string(out.size()) +
                    " lines, recording.json says " + std::to_string(e.frames) + " frames");
  return out;
}

Calibration sim_calibration(int view_size) {
  Calibration c;
  const int eye = 2 * view_size;
  c.sphere_radius = 10.0;
  c.pano_width = c.pano_height = eye;
  c.fisheye.kind = FisheyeKind::kKannalaBrandt;
  c.fisheye.k = {0.02, -0.005, 0.001, -0.0002};
  // The view's corners sit at 88 degrees off-axis, so every view pixel is inside the lens and
  // the VR180 panorama (a real fisheye's corners are black; the simulator's are not).
  c.fisheye.fx = c.fisheye.fy =
      std::sqrt(2.0) * 0.5 * eye / c.fisheye.radius(88.0 * std::numbers::pi / 180.0);
  c.fisheye.cx = c.fisheye.cy = 0.5 * eye;
  c.raw_width = 2 * eye;
  c.raw_height = eye;
  c.crop_x = c.crop_y = 0.0;
  c.crop_width = c.crop_height = eye;
  c.view_width = c.view_height = view_size;
  c.validate("sim calibration");
  return c;
}

RawWriteSummary write_raw_recording(const io::LeRobotDataset& ds, const Calibration& calib,
                                    const fs::path& out, const RawWriteOptions& options) {
  calib.validate("calibration");
  if (fs::exists(out)) throw UserError(out.string() + ": already exists; not overwritten");
  std::string head_key = options.head_key;
  if (head_key.empty()) {
    for (const auto& cam : ds.cameras())
      if (cam.key == "observation.images.cam_high") head_key = cam.key;
    if (head_key.empty()) {
      if (ds.cameras().empty()) throw UserError(ds.root().string() + ": dataset has no video features");
      head_key = ds.cameras().front().key;
    }
  }
  const io::CameraInfo* head = nullptr;
  std::vector<const io::CameraInfo*> wrists;
  for (const auto& cam : ds.cameras()) {
    if (cam.key == head_key)
      head = &cam;
    else
      wrists.push_back(&cam);
  }
  if (!head) throw UserError(ds.root().string() + ": no camera '" + head_key + "'");
  if (head->width != calib.view_width || head->height != calib.view_height)
    throw UserError("calibration: view is " + std::to_string(calib.view_width) + "x" +
                    std::to_string(calib.view_height) + " but " + head_key + " frames are " +
                    std::to_string(head->width) + "x" + std::to_string(head->height));
  if (calib.raw_width % 2 || calib.raw_height % 2)
    throw UserError("calibration: raw size must be even for the H.264 head video");
  // The unfiltered gaze: a gaze_raw column, else the simulator's meta/sim_truth.json
  // episodes[].gaze_raw ([x, y] or null per frame), else the (filtered) observation.gaze.
  std::string gaze_col = "observation.gaze_raw";
  std::map<std::int64_t, nlohmann::json> truth_raw;
  if (!ds.has_feature(gaze_col)) {
    const fs::path tp = ds.root() / "meta" / "sim_truth.json";
    if (fs::exists(tp)) {
      const nlohmann::json truth = read_json_file(tp);
      if (truth.contains("episodes") && truth["episodes"].is_array())
        for (const auto& e : truth["episodes"])
          if (e.contains("episode_index") && e.contains("gaze_raw") && e["gaze_raw"].is_array())
            truth_raw[e["episode_index"].get<std::int64_t>()] = e["gaze_raw"];
    }
    gaze_col = truth_raw.empty() ? "observation.gaze" : "meta/sim_truth.json:gaze_raw";
  }
  if (truth_raw.empty() && !ds.has_feature(gaze_col))
    throw UserError(ds.root().string() + ": no observation.gaze_raw or observation.gaze feature");

  remove_stale_temps(out);
  const fs::path tmp = temp_path_for(out);
  fs::create_directories(tmp);
  RawWriteSummary summary;
  summary.gaze_source = gaze_col;
  try {
    RawRecording rec;
    rec.root = tmp;
    rec.fps = ds.fps();
    rec.robot_type = ds.info().value("robot_type", nlohmann::json("aloha")).is_string()
                         ? ds.info()["robot_type"].get<std::string>()
                         : "aloha";
    rec.head_camera = short_camera(head_key);
    for (const auto* w : wrists) rec.wrist_cameras.push_back(short_camera(w->key));
    const bool has_state = ds.has_feature("observation.state");
    const bool has_action = ds.has_feature("action");
    auto dim_of = [&](const std::string& f) -> int {
      if (!ds.has_feature(f)) return 0;
      const auto& shape = ds.features()[f]["shape"];
      return shape.is_array() && !shape.empty() ? shape[0].get<int>() : 1;
    };
    rec.state_dim = dim_of("observation.state");
    rec.action_dim = dim_of("action");
    if (has_state) rec.state_names = ds.features()["observation.state"].value("names", nlohmann::json());
    if (has_action) rec.action_names = ds.features()["action"].value("names", nlohmann::json());

    const io::VideoOptions vopts{io::VideoCodec::kH264, options.crf, 30, 12, "yuv420p", 0};
    ImageRGB8 view, raw, wrist;
    for (std::int64_t ep = 0; ep < ds.num_episodes(); ++ep) {
      const io::EpisodeMeta& em = ds.episode(ep);
      RawEpisode re;
      char name[32];
      std::snprintf(name, sizeof name, "episode_%06lld", static_cast<long long>(em.episode_index));
      re.dir = name;
      re.task = em.tasks.empty() ? "" : em.tasks.front();
      re.frames = em.length;
      const fs::path dir = tmp / re.dir;
      fs::create_directories(dir);

      const auto cols = ds.read_columns(ep);
      const io::Column& ts = cols.at("timestamp");
      const io::Column* gz = truth_raw.empty() ? &cols.at(gaze_col) : nullptr;
      const io::Column* valid =
          cols.count("observation.gaze_valid") ? &cols.at("observation.gaze_valid") : nullptr;
      const nlohmann::json* traw = nullptr;
      if (!truth_raw.empty()) {
        auto it = truth_raw.find(em.episode_index);
        if (it == truth_raw.end() || static_cast<std::int64_t>(it->second.size()) != em.length)
          throw UserError(ds.root().string() + "/meta/sim_truth.json: no gaze_raw of " +
                          std::to_string(em.length) + " frames for episode " +
                          std::to_string(em.episode_index));
        traw = &it->second;
      }
      {
        std::ofstream g(dir / "gaze.jsonl");
        for (std::int64_t i = 0; i < em.length; ++i) {
          std::optional<Vec2> q;
          if (traw) {
            const auto& v = (*traw)[i];
            if (v.is_array() && v.size() == 2) q = Vec2{v[0].get<double>(), v[1].get<double>()};
          } else if (!valid || valid->at(i) != 0.0) {
            q = Vec2{gz->at(i, 0), gz->at(i, 1)};
          }
          std::optional<GazeRay> ray;
          if (q && std::isfinite(q->x) && std::isfinite(q->y)) ray = view_to_gaze_ray(calib, *q, options.eye);
          g << "{\"frame\": " << i << ", \"t\": " << json_number(ts.at(i))
            << ", \"valid\": " << (ray ? "true" : "false");
          if (ray) {
            g << ", \"origin\": [" << json_number(ray->origin.x) << ", " << json_number(ray->origin.y) << ", "
              << json_number(ray->origin.z) << "], \"direction\": [" << json_number(ray->direction.x) << ", "
              << json_number(ray->direction.y) << ", " << json_number(ray->direction.z) << "]";
          } else {
            g << ", \"origin\": null, \"direction\": null";
            ++summary.invalid_gaze;
          }
          g << "}\n";
        }
        if (!g) throw UserError((dir / "gaze.jsonl").string() + ": write failed");
      }
      {
        std::ofstream rb(dir / "robot.jsonl");
        for (std::int64_t i = 0; i < em.length; ++i) {
          rb << "{\"frame\": " << i << ", \"t\": " << json_number(ts.at(i)) << ", \"state\": [";
          for (int k = 0; k < rec.state_dim; ++k)
            rb << (k ? ", " : "") << json_number(cols.at("observation.state").at(i, k));
          rb << "], \"action\": [";
          for (int k = 0; k < rec.action_dim; ++k)
            rb << (k ? ", " : "") << json_number(cols.at("action").at(i, k));
          rb << "]}\n";
        }
        if (!rb) throw UserError((dir / "robot.jsonl").string() + ": write failed");
      }
      {
        auto reader = ds.open_video(ep, head_key);
        io::VideoEncoder enc(dir / "head.mp4", calib.raw_width, calib.raw_height, ds.fps(), vopts);
        while (reader->next(view)) {
          render_raw_from_view(calib, view.view(), raw);
          enc.add_frame(raw.view());
        }
        enc.finish();
        if (enc.frames_written() != em.length)
          throw UserError(ds.root().string() + ": episode " + std::to_string(ep) + " has " +
                          std::to_string(enc.frames_written()) + " head frames, expected " +
                          std::to_string(em.length));
      }
      for (const auto* w : wrists) {
        auto reader = ds.open_video(ep, w->key);
        io::VideoEncoder enc(dir / (short_camera(w->key) + ".mp4"), w->width, w->height, ds.fps(), vopts);
        while (reader->next(wrist)) enc.add_frame(wrist.view());
        enc.finish();
      }
      rec.episodes.push_back(re);
      ++summary.episodes;
      summary.frames += em.length;
      if (options.progress)
        std::fprintf(stderr, "\rmake-raw: episode %lld/%lld", static_cast<long long>(ep + 1),
                     static_cast<long long>(ds.num_episodes()));
    }
    if (options.progress) std::fprintf(stderr, "\n");
    save_calibration(calib, tmp / "calibration.json");
    write_json_atomic(tmp / "recording.json", raw_recording_to_json(rec));
    commit_temp(tmp, out);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
  return summary;
}

}  // namespace gp::prompt
