#pragma once
// CLIP image preprocessing, equivalent to transformers' CLIPImageProcessor (slow path), no torch.
//
//  1. resize so the shortest edge is `shortest_edge` (the long edge becomes
//     int(shortest_edge * long / short), truncated), with Pillow's BICUBIC resampling on uint8:
//     separable a = -0.5 cubic kernel widened by the scale when downscaling (antialias),
//     horizontal pass then vertical pass, 22-bit fixed-point weights and a uint8 intermediate,
//     as Pillow's Resample.c does, so results are bit-identical to PIL (tests/model);
//  2. centre crop crop_height x crop_width: top = (H - ch) / 2, left = (W - cw) / 2 (floor),
//     zero padding where the image is smaller;
//  3. rescale: float(double(v) * rescale_factor); 4. normalise: (x - mean[c]) / std[c] in float.
// Output: float32 CHW [3, crop_height, crop_width], the `pixel_values` of one image.
// Input: gp::ConstImageView, RGB8 HWC (core/image.h), any size >= 1x1.
// Pure functions; thread-safe.

#include <array>
#include <filesystem>
#include <vector>

#include "core/image.h"

namespace gp::model {

struct ClipImageProcessorConfig {
  bool do_resize = true;
  int shortest_edge = 224;
  bool do_center_crop = true;
  int crop_height = 224;
  int crop_width = 224;
  bool do_rescale = true;
  double rescale_factor = 1.0 / 255.0;
  bool do_normalize = true;
  std::array<float, 3> mean{0.48145466f, 0.4578275f, 0.40821073f};
  std::array<float, 3> std{0.26862954f, 0.26130258f, 0.27577711f};
};

// preprocessor_config.json in `dir` when present (size as int, {"shortest_edge"} or
// {"height","width"} -> the same as shortest_edge when square; crop_size int or
// {"height","width"}; resample must be 3 = bicubic), else the CLIP defaults above.
// UserError naming the file and field on bad values.
ClipImageProcessorConfig load_clip_image_processor_config(const std::filesystem::path& dir);
// Defaults scaled to a model whose image_size is not 224 (shortest edge = crop = image_size).
ClipImageProcessorConfig clip_image_processor_for_size(int image_size);

// Pillow-exact BICUBIC resize of an RGB8 image to out_width x out_height (both >= 1).
ImageRGB8 resize_bicubic_pil(ConstImageView image, int out_width, int out_height);

// The whole pipeline: [3, crop_height, crop_width] float32, channel-major.
std::vector<float> clip_preprocess(ConstImageView image, const ClipImageProcessorConfig& config = {});

}  // namespace gp::model
