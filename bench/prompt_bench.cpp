// `gazeprompt bench prompt [dataset=DIR] [cue=NAME]`: export throughput (head frames per
// second through decode -> cue -> crosshair -> encode) against a bare `ffmpeg` transcode of
// the same head video files with the same codec settings, measured in one run.
// Without dataset= a synthetic dataset (2 episodes x 150 frames, 224x224 AV1) is written first.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "bench/harness.h"
#include "core/crosshair.h"
#include "io/lerobot.h"
#include "io/video.h"
#include "prompt/export.h"

namespace {

namespace fs = std::filesystem;

fs::path synthetic_dataset(const fs::path& root) {
  gp::io::DatasetSpec spec;
  spec.fps = 15;
  spec.features = {{"observation.gaze", "float32", 2, nullptr},
                   {"observation.gaze_valid", "bool", 1, nullptr}};
  spec.cameras = {{"observation.images.cam_high", 224, 224, ""}};
  gp::io::LeRobotWriter w(root, spec);
  gp::ImageRGB8 img(224, 224);
  for (int e = 0; e < 2; ++e) {
    for (int i = 0; i < 150; ++i) {
      for (int y = 0; y < 224; ++y)
        for (int x = 0; x < 224; ++x) {
          std::uint8_t* p = img.view().pixel(x, y);
          p[0] = static_cast<std::uint8_t>((x + 2 * i) & 255);
          p[1] = static_cast<std::uint8_t>((y * 3 + e * 40) & 255);
          p[2] = static_cast<std::uint8_t>((x ^ y) & 255);
        }
      gp::io::FrameData f;
      f.values["observation.gaze"] = {60.0 + i * 0.5, 100.0 + 30 * std::sin(i * 0.1)};
      f.values["observation.gaze_valid"] = {1.0};
      f.images["observation.images.cam_high"] = img.view();
      w.add_frame(f);
    }
    w.save_episode("synthetic");
  }
  w.finalize();
  return root;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

const bool registered = gp::bench::register_suite(
    "prompt",
    "export throughput vs a bare ffmpeg transcode of the same head video ([dataset=DIR] [cue=NAME])",
    [](gp::bench::Reporter& r, const std::vector<std::string>& args) {
      fs::path dataset;
      std::string cue = "gaze";
      for (const std::string& a : args) {
        if (a.rfind("dataset=", 0) == 0) dataset = a.substr(8);
        if (a.rfind("cue=", 0) == 0) cue = a.substr(4);
      }
      const fs::path tmp = fs::temp_directory_path() / ("gp_prompt_bench_" + std::to_string(::getpid()));
      fs::remove_all(tmp);
      fs::create_directories(tmp);
      if (dataset.empty()) dataset = synthetic_dataset(tmp / "in");
      const auto ds = gp::io::LeRobotDataset::open(dataset);
      std::string head = "observation.images.cam_high";
      const gp::io::CameraInfo* cam = nullptr;
      for (const auto& c : ds.cameras())
        if (c.key == head) cam = &c;
      if (!cam) {
        cam = &ds.cameras().front();
        head = cam->key;
      }
      const auto& finfo = ds.features()[head].value("info", nlohmann::json::object());
      const int crf = finfo.value("video.crf", 30), gop = finfo.value("video.g", 2),
                preset = finfo.value("video.preset", 12);
      const int reps = r.options().repetitions > 0 ? r.options().repetitions : 3;

      std::vector<double> export_fps, ffmpeg_fps;
      std::int64_t frames = 0;
      for (int rep = 0; rep < reps; ++rep) {
        const fs::path out = tmp / ("out" + std::to_string(rep));
        gp::prompt::ExportOptions o;
        o.in = dataset;
        o.out = out;
        o.cue = cue;
        o.head_key = head;
        const auto t0 = std::chrono::steady_clock::now();
        const auto s = gp::prompt::export_dataset(o);
        export_fps.push_back(s.frames / seconds_since(t0));
        frames = s.frames;
        fs::remove_all(out);

        // The reference: ffmpeg decoding and re-encoding every head video file with the same
        // encoder and settings (no drawing, no copying, no stats).
        const auto t1 = std::chrono::steady_clock::now();
        for (const auto& e : fs::recursive_directory_iterator(dataset / "videos" / head)) {
          if (!e.is_regular_file() || e.path().extension() != ".mp4") continue;
          const std::string codec = cam->codec == "h264" ? "libx264" : "libsvtav1";
          const std::string preset_arg = cam->codec == "h264" ? "" : " -preset " + std::to_string(preset);
          const std::string cmd = "ffmpeg -nostdin -y -loglevel error -i '" + e.path().string() + "' -c:v " +
                                  codec + " -g " + std::to_string(gop) + " -crf " + std::to_string(crf) +
                                  preset_arg + " -pix_fmt yuv420p '" + (tmp / "ref.mp4").string() + "'";
          if (std::system(cmd.c_str()) != 0)
            std::fprintf(stderr, "bench prompt: ffmpeg failed: %s\n", cmd.c_str());
        }
        ffmpeg_fps.push_back(frames / seconds_since(t1));
      }
      std::sort(export_fps.begin(), export_fps.end());
      std::sort(ffmpeg_fps.begin(), ffmpeg_fps.end());
      const double ratio = ffmpeg_fps[ffmpeg_fps.size() / 2] / export_fps[export_fps.size() / 2];
      nlohmann::json extra = {
          {"frames", frames}, {"cue", cue},       {"codec", cam->codec}, {"crf", crf},
          {"g", gop},         {"preset", preset}, {"width", cam->width}, {"height", cam->height}};
      r.record("export_fps", "frames/s", export_fps, extra);
      r.record("ffmpeg_transcode_fps", "frames/s", ffmpeg_fps, extra);
      extra["definition"] = "median ffmpeg frames/s / median export frames/s (target <= 1.25)";
      r.record("ffmpeg_over_export", "ratio", {ratio}, extra);
      fs::remove_all(tmp);
    });

}  // namespace
