#include "train/sample_images.h"

#include <algorithm>
#include <vector>

#include "core/error.h"
#include "io/png.h"

namespace gp::train {

void write_sample_png(const std::filesystem::path& path, const ImageRGB8& image) {
  io::write_png(path, image.view());
}

void write_heatmap_png(const std::filesystem::path& path, std::span<const float> probs, int size) {
  GP_CHECK(probs.size() == static_cast<std::size_t>(size) * size, "heatmap size");
  const float mx = std::max(1e-30f, *std::max_element(probs.begin(), probs.end()));
  std::vector<std::uint8_t> g(probs.size());
  for (std::size_t i = 0; i < probs.size(); ++i)
    g[i] = static_cast<std::uint8_t>(std::clamp(probs[i] / mx * 255.0f + 0.5f, 0.0f, 255.0f));
  io::write_png_gray(path, g, size, size);
}

}  // namespace gp::train
