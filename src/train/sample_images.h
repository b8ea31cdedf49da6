#pragma once
// PNG files for evaluation samples, through io's PNG writer (atomic).
#include <filesystem>
#include <span>

#include "core/image.h"

namespace gp::train {

void write_sample_png(const std::filesystem::path& path, const ImageRGB8& image);
// probs: [size*size] probabilities; written as 8-bit grayscale scaled by 255 / max(probs).
void write_heatmap_png(const std::filesystem::path& path, std::span<const float> probs, int size);

}  // namespace gp::train
