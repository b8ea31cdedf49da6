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

std::shared_ptr<ReducedPrecision> reduced_precision(PredictorRun& run, torch::Dtype dtype) {
  if (run.reduced && run.reduced->dtype == dtype) return run.reduced;
  const auto& vision = run.encoders.clip().vision;
  GP_CHECK(!vision.is_empty() && !run.head.is_empty(), "reduced_precision needs a loaded run");
  const torch::Device device = run.encoders.device();
  run.reduced = std::make_shared<ReducedPrecision>(
      ReducedPrecision{dtype, FastClipVision(vision, dtype, device), copy_head(run.head, dtype, device)});
  return run.reduced;
}

}  // namespace gp::model
