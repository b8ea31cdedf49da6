#include "test_support.h"

#include <unistd.h>

#include <cmath>
#include <random>
#include <string>

#include "io/lerobot.h"

namespace gp::prompt::testing {

namespace fs = std::filesystem;

TempDir::TempDir() {
  std::string tmpl = (fs::temp_directory_path() / "gp_prompt_test_XXXXXX").string();
  path = mkdtemp(tmpl.data());
}
TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path, ec);
}

std::vector<TinyEpisode> write_tiny_dataset(const fs::path& root, int episodes, int frames, int size,
                                            unsigned seed, bool av1, const std::string& version) {
  io::DatasetSpec spec;
  spec.fps = 15;
  spec.codebase_version = version;
  spec.features = {{"observation.state", "float32", 4, nullptr},
                   {"action", "float32", 4, nullptr},
                   {"observation.gaze", "float32", 2, nlohmann::json::array({"x", "y"})},
                   {"observation.gaze_valid", "bool", 1, nullptr},
                   {"observation.gaze_raw", "float32", 2, nlohmann::json::array({"x", "y"})}};
  spec.cameras = {{"observation.images.cam_high", size, size, ""},
                  {"observation.images.cam_left_wrist", 32, 24, ""}};
  spec.video.codec = av1 ? io::VideoCodec::kAv1 : io::VideoCodec::kH264;
  io::LeRobotWriter w(root, spec);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.3, 0.7);
  std::vector<TinyEpisode> out;
  ImageRGB8 head(size, size), wrist(32, 24);
  for (int e = 0; e < episodes; ++e) {
    TinyEpisode ep;
    const double x0 = u(rng) * size, y0 = u(rng) * size;
    const double vx = (u(rng) - 0.5) * size / 20, vy = (u(rng) - 0.5) * size / 20;
    for (int i = 0; i < frames; ++i) {
      Vec2 g{std::clamp(x0 + vx * i, 1.0, size - 1.0), std::clamp(y0 + vy * i, 1.0, size - 1.0)};
      g.x = static_cast<float>(g.x);
      g.y = static_cast<float>(g.y);
      const bool valid = !(i % 7 == 3);  // a dropout every seventh frame
      ep.gaze_raw.push_back(g);
      ep.gaze_valid.push_back(valid);
      for (int y = 0; y < size; ++y) {
        for (int x = 0; x < size; ++x) {
          std::uint8_t* p = head.view().pixel(x, y);
          const bool disc = std::hypot(x + 0.5 - g.x, y + 0.5 - g.y) < size / 10.0;
          p[0] = disc ? 250 : static_cast<std::uint8_t>(40 + 150 * x / size);
          p[1] = disc ? 120 : static_cast<std::uint8_t>(60 + 100 * y / size);
          p[2] = disc ? 30 : 90;
        }
      }
      for (auto& b : wrist.data) b = static_cast<std::uint8_t>(20 * e + 3 * i);
      io::FrameData f;
      f.values["observation.state"] = {0.1 * i, 0.2, -0.1 * e, 0.0};
      f.values["action"] = {0.1 * i + 0.05, 0.2, -0.1 * e, 1.0};
      f.values["observation.gaze"] = {g.x, g.y};
      f.values["observation.gaze_valid"] = {valid ? 1.0 : 0.0};
      f.values["observation.gaze_raw"] = {g.x, g.y};
      f.images["observation.images.cam_high"] = head.view();
      f.images["observation.images.cam_left_wrist"] = wrist.view();
      w.add_frame(f);
    }
    w.save_episode(e % 2 ? "stack the cubes" : "catch the ball");
    out.push_back(ep);
  }
  w.finalize();
  return out;
}

int temporaries_of(const std::filesystem::path& target) {
  int n = 0;
  // Appended piecewise: `"." + string + ...` trips GCC 12's false -Wrestrict (bug 105329).
  std::string prefix = ".";
  prefix += target.filename().string();
  prefix += ".tmp-";
  for (const auto& e : std::filesystem::directory_iterator(target.parent_path()))
    if (e.path().filename().string().rfind(prefix, 0) == 0) ++n;
  return n;
}

}  // namespace gp::prompt::testing
