#pragma once
// Batches of CLIP pixel_values as torch tensors (see preprocess.h for the pipeline).

#include <torch/torch.h>

#include <vector>

#include "model/preprocess.h"

namespace gp::model {

// [B, 3, crop_height, crop_width] float32 on CPU, one image per batch entry.
torch::Tensor clip_pixel_values(const std::vector<ConstImageView>& images,
                                const ClipImageProcessorConfig& config = {});

// The gaze predictor's preprocessing, the one used by training (feature cache), evaluation,
// streaming and the benchmark: the WHOLE frame (no crop, so every pixel the gaze may fall on is
// seen) resized to size x size (bilinear, antialiased, align_corners false) when it is not
// already that size, scaled to [0, 1] and normalised with CLIP's mean/std
// (ClipImageProcessorConfig's defaults). rgb: uint8 [H, W, 3] (HWC, any strides) on any device;
// returns float32 [1, 3, size, size] on the same device.
torch::Tensor predictor_pixels(const torch::Tensor& rgb, std::int64_t size);

}  // namespace gp::model
