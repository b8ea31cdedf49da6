#pragma once
// An in-memory GazeDataSource for tests and benchmarks: each frame is a dark image with a bright square at
// the gaze point, which wanders per episode; task "a" and "b" use different instructions. With
// `two_instructions`, task "a"'s odd episodes say "look at the yellow square" instead.
#include <cmath>
#include <string>
#include <vector>

#include "core/error.h"
#include "train/data.h"

namespace gp::train {

class SyntheticSource : public GazeDataSource {
 public:
  SyntheticSource(int episodes_per_task, int length, int size, std::string identity = "synthetic-v1",
                  bool two_instructions = false)
      : size_(size), identity_(std::move(identity)) {
    std::int64_t idx = 0;
    for (int t = 0; t < 2; ++t)
      for (int e = 0; e < episodes_per_task; ++e, ++idx) {
        GazeEpisode ep;
        ep.episode_index = idx;
        // Built, then moved in: assigning the literal trips GCC 12's false -Wrestrict in
        // std::string's replace (GCC bug 105329), which fails -DGP_WERROR=ON builds.
        ep.task = std::string(t == 0 ? "a" : "b");
        ep.instruction =
            t == 0 ? (two_instructions && e % 2 ? "look at the yellow square" : "look at the square")
                   : "watch the block";
        ep.length = length + static_cast<int>(idx % 3) * 5;
        for (std::int64_t f = 0; f < ep.length; ++f) {
          const double ph = 0.1 * static_cast<double>(f) + static_cast<double>(idx);
          ep.gaze.push_back({size * (0.5 + 0.3 * std::sin(ph)), size * (0.5 + 0.3 * std::cos(1.3 * ph))});
        }
        episodes_.push_back(ep);
      }
  }
  const std::vector<GazeEpisode>& episodes() const override { return episodes_; }
  int width() const override { return size_; }
  int height() const override { return size_; }
  std::string identity() const override { return identity_; }
  std::vector<ImageRGB8> read_frames(std::int64_t episode_index,
                                     const std::vector<std::int64_t>& frames) const override {
    ++reads;
    const auto& ep = episode(episode_index);
    std::vector<ImageRGB8> out;
    for (auto f : frames) {
      ImageRGB8 img(size_, size_);
      const auto g = ep.gaze[static_cast<std::size_t>(f)];
      const int r = size_ / 14;
      for (int y = 0; y < size_; ++y)
        for (int x = 0; x < size_; ++x)
          if (std::abs(x + 0.5 - g.x) < r && std::abs(y + 0.5 - g.y) < r) {
            auto* p = img.view().pixel(x, y);
            p[0] = 255;
            p[1] = 220;
            p[2] = 40;
          }
      out.push_back(std::move(img));
    }
    return out;
  }
  mutable int reads = 0;

 private:
  int size_;
  std::string identity_;
  std::vector<GazeEpisode> episodes_;
};

}  // namespace gp::train
