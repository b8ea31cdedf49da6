#include "model/preprocess_torch.h"

#include <cstring>

#include "core/error.h"

namespace gp::model {

torch::Tensor clip_pixel_values(const std::vector<ConstImageView>& images,
                                const ClipImageProcessorConfig& config) {
  const int ch = config.crop_height, cw = config.crop_width;
  auto out =
      torch::empty({static_cast<std::int64_t>(images.size()), 3, ch, cw}, torch::kFloat32);  // [B, 3, H, W]
  for (std::size_t i = 0; i < images.size(); ++i) {
    const auto v = clip_preprocess(images[i], config);
    auto dst = out[static_cast<std::int64_t>(i)];
    if (static_cast<std::int64_t>(v.size()) != dst.numel()) {
      // do_center_crop == false keeps the resized size, which must then equal the crop size.
      throw UserError("clip_pixel_values: image " + std::to_string(i) + " does not preprocess to " +
                      std::to_string(ch) + "x" + std::to_string(cw));
    }
    std::memcpy(dst.data_ptr<float>(), v.data(), v.size() * sizeof(float));
  }
  return out;
}

torch::Tensor predictor_pixels(const torch::Tensor& rgb, std::int64_t size) {
  GP_CHECK(rgb.dim() == 3 && rgb.size(2) == 3 && rgb.scalar_type() == torch::kUInt8,
           "predictor_pixels: uint8 [H, W, 3]");
  static const ClipImageProcessorConfig clip;
  auto x = rgb.permute({2, 0, 1}).unsqueeze(0).to(torch::kFloat32).div(255.0);  // [1,3,H,W]
  if (x.size(2) != size || x.size(3) != size) {
    x = torch::nn::functional::interpolate(x, torch::nn::functional::InterpolateFuncOptions()
                                                  .size(std::vector<std::int64_t>{size, size})
                                                  .mode(torch::kBilinear)
                                                  .align_corners(false)
                                                  .antialias(true));
  }
  // Per-channel scalars: no constant tensors to create (or copy to a device) on every call.
  std::vector<torch::Tensor> planes;
  for (int c = 0; c < 3; ++c) planes.push_back((x.select(1, c) - clip.mean[c]) / clip.std[c]);
  return torch::stack(planes, 1);
}

}  // namespace gp::model
