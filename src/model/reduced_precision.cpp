#include "model/reduced_precision.h"

#include "core/error.h"

namespace gp::model {

GazePredictor copy_head(const GazePredictor& head, torch::Dtype dtype, torch::Device device) {
  torch::NoGradGuard no_grad;
  GazePredictor copy(head->config());
  auto source = head->named_parameters(true);
  for (auto& p : copy->named_parameters(true)) p.value().copy_(source[p.key()]);
  auto source_buffers = head->named_buffers(true);
  for (auto& b : copy->named_buffers(true)) b.value().copy_(source_buffers[b.key()]);
  copy->to(device, dtype);
  // The last convolution makes the logits: in float32, so that the softmax and the 3x3 readout
  // see them unrounded (bf16 keeps 8 mantissa bits, enough to swap two near-equal peaks).
  for (auto& m : copy->modules(false)) {
    if (auto* conv = m->as<torch::nn::Conv2dImpl>()) conv->to(device, torch::kFloat32);
  }
  copy->eval();
  return copy;
}

bool FastDecoder::supported(const PredictorConfig& config) {
  if (!PackedLinear::supported()) return false;
  int in = config.fusion_dim;
  for (int c : config.upsampler_channels) {
    if (c % 16 != 0 || in % 2 != 0) return false;
    in = c;
  }
  return true;
}

FastDecoder::FastDecoder(const GazePredictor& head) : grid_(head->config().grid) {
  GP_CHECK(supported(head->config()), "FastDecoder: unsupported configuration or CPU");
  torch::NoGradGuard no_grad;
  for (const auto& module : head->upsampler()->children()) {
    if (const auto* up = module->as<torch::nn::ConvTranspose2dImpl>()) {
      const auto& w = up->weight;  // [Cin, Cout, 2, 2]
      const auto cout = w.size(1);
      stages_.emplace_back(w.permute({2, 3, 1, 0}).reshape({4 * cout, w.size(0)}), up->bias.repeat({4}));
    } else if (const auto* conv = module->as<torch::nn::Conv2dImpl>()) {
      conv_w_ = conv->weight.detach().to(torch::kCPU, torch::kFloat32).clone();
      conv_b_ = conv->bias.detach().to(torch::kCPU, torch::kFloat32).clone();
    }
  }
  GP_CHECK(!stages_.empty() && conv_w_.defined(),
           "FastDecoder: the head's upsampler has an unexpected layout");
}

torch::Tensor FastDecoder::forward(const torch::Tensor& tokens) const {
  const auto b = tokens.size(0);
  torch::Tensor y = tokens.to(torch::kBFloat16).contiguous();  // [B,14,14,D] as rows (b, y, x)
  std::int64_t h = grid_, w = grid_;
  for (const auto& stage : stages_) {
    y = stage.forward_upsample2x(y.view({-1, stage.in_features()}), b, h, w, PackedLinear::Epilogue::kGelu);
    h *= 2;
    w *= 2;
  }
  // [B,H,W,C] channels-last -> the NCHW view with channels-last strides that conv2d takes as such.
  const auto logits = at::conv2d(y.to(torch::kFloat32).permute({0, 3, 1, 2}), conv_w_, conv_b_, 1, 1);
  return logits.squeeze(1).contiguous();  // [B,224,224]
}

std::shared_ptr<ReducedPrecision> reduced_precision(PredictorRun& run, torch::Dtype dtype) {
  if (run.reduced && run.reduced->dtype == dtype) return run.reduced;
  GP_CHECK(!run.encoders.clip().vision.is_empty() && !run.head.is_empty(),
           "reduced_precision needs a loaded run");
  const torch::Device device = run.encoders.device();
  std::shared_ptr<const FastDecoder> decoder;
  if (dtype == torch::kBFloat16 && device.is_cpu() && FastDecoder::supported(run.head->config()))
    decoder = std::make_shared<const FastDecoder>(run.head);
  run.reduced = std::make_shared<ReducedPrecision>(
      ReducedPrecision{dtype, run.encoders.fast_vision(dtype), copy_head(run.head, dtype, device), decoder});
  return run.reduced;
}

}  // namespace gp::model
