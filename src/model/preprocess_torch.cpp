#include "model/preprocess_torch.h"

#include <cstring>

#include "core/error.h"

namespace gp::model {

torch::Tensor clip_pixel_values(const std::vector<ConstImageView>& images, const ClipImageProcessorConfig& config) {
  const int ch = config.crop_height, cw = config.crop_width;
  auto out = torch::empty({static_cast<std::int64_t>(images.size()), 3, ch, cw}, torch::kFloat32);  // [B, 3, H, W]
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

}  // namespace gp::model
