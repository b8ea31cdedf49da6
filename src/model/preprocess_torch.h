#pragma once
// Batches of CLIP pixel_values as torch tensors (see preprocess.h for the pipeline).

#include <torch/torch.h>

#include <vector>

#include "model/preprocess.h"

namespace gp::model {

// [B, 3, crop_height, crop_width] float32 on CPU, one image per batch entry.
torch::Tensor clip_pixel_values(const std::vector<ConstImageView>& images, const ClipImageProcessorConfig& config = {});

}  // namespace gp::model
