#pragma once
// Helpers shared by the io tests: tiny synthetic datasets in a per-test temp directory.

#include <filesystem>
#include <random>
#include <string>

#include "io/lerobot.h"

namespace gp::io::testing {

inline std::filesystem::path temp_dir(const std::string& name) {
  auto p = std::filesystem::temp_directory_path() / ("gp_io_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

// Deterministic test picture: a smooth gradient plus a moving square (codec-friendly).
inline ImageRGB8 test_image(int w, int h, int t, int cam) {
  ImageRGB8 img(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = img.view().pixel(x, y);
      p[0] = static_cast<std::uint8_t>((x * 255) / w);
      p[1] = static_cast<std::uint8_t>((y * 255) / h);
      p[2] = static_cast<std::uint8_t>(60 * cam + 20);
      const int sx = (t * 3) % (w - 8), sy = h / 3;
      if (x >= sx && x < sx + 8 && y >= sy && y < sy + 8) p[0] = p[1] = p[2] = 250;
    }
  }
  return img;
}

inline DatasetSpec small_spec(int cameras = 1, VideoCodec codec = VideoCodec::kAv1) {
  DatasetSpec spec;
  spec.fps = 10;
  spec.features = {{"observation.state", "float32", 4, nlohmann::json::array({"a", "b", "c", "d"})},
                   {"action", "float32", 4, nlohmann::json::array({"a", "b", "c", "d"})},
                   {"observation.gaze", "float32", 2, nlohmann::json::array({"x", "y"})},
                   {"observation.gaze_valid", "bool", 1, nullptr}};
  const char* names[] = {"observation.images.cam_high", "observation.images.cam_left_wrist",
                         "observation.images.cam_right_wrist"};
  for (int i = 0; i < cameras; ++i) spec.cameras.push_back({names[i], 64, 64, ""});
  spec.video.codec = codec;
  return spec;
}

inline double state_value(int ep, int t, int k) { return 0.25 * ep + 0.01 * t + 0.1 * k; }

// Writes `episodes` episodes of lengths 5, 6, 7... to `root`, cameras of width x height.
inline void write_small(const std::filesystem::path& root, int episodes, int cameras = 1,
                        VideoCodec codec = VideoCodec::kAv1, const std::string& version = "v3.0",
                        int width = 64, int height = 64) {
  DatasetSpec spec = small_spec(cameras, codec);
  spec.codebase_version = version;
  for (auto& c : spec.cameras) {
    c.width = width;
    c.height = height;
  }
  LeRobotWriter w(root, spec);
  for (int ep = 0; ep < episodes; ++ep) {
    for (int t = 0; t < 5 + ep; ++t) {
      FrameData f;
      std::vector<ImageRGB8> imgs;
      for (int c = 0; c < cameras; ++c) imgs.push_back(test_image(width, height, t, c));
      f.values["observation.state"] = {state_value(ep, t, 0), state_value(ep, t, 1), state_value(ep, t, 2),
                                       state_value(ep, t, 3)};
      f.values["action"] = {-state_value(ep, t, 0), 1, 2, 3};
      f.values["observation.gaze"] = {10.5 + t, 20.25 + ep};
      f.values["observation.gaze_valid"] = {t % 3 == 2 ? 0.0 : 1.0};
      for (int c = 0; c < cameras; ++c) f.images[spec.cameras[c].key] = imgs[c].view();
      w.add_frame(f);
    }
    w.save_episode(ep % 2 ? "stack yellow bowls" : "stack red bowls");
  }
  w.finalize();
}

inline double mean_abs_diff(const ImageRGB8& a, const ImageRGB8& b) {
  if (a.width != b.width || a.height != b.height) return 1e9;
  double s = 0;
  for (std::size_t i = 0; i < a.data.size(); ++i) s += std::abs(int(a.data[i]) - int(b.data[i]));
  return s / a.data.size();
}

}  // namespace gp::io::testing
