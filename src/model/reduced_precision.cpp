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

bool FastFusion::supported(const PredictorConfig& config) {
  return PackedLinear::supported() && config.fusion_dim % 2 == 0 && config.fusion_ffn % 2 == 0 &&
         config.fusion_layers > 0;
}

FastFusion::FastFusion(const GazePredictor& head) : config_(head->config()) {
  GP_CHECK(supported(config_), "FastFusion: unsupported configuration or CPU");
  torch::NoGradGuard no_grad;
  const auto params = head->named_parameters(true);
  auto get = [&](const std::string& name) {
    const auto* t = params.find(name);
    GP_CHECK(t != nullptr, "FastFusion: the head has no expected parameter");
    return t->detach().to(torch::kCPU, torch::kBFloat16).clone();
  };
  temporal_ = get("temporal_emb");
  final_ln_w_ = get("final_ln.weight");
  final_ln_b_ = get("final_ln.bias");
  for (int l = 0; l < config_.fusion_layers; ++l) {
    const std::string p = "fusion" + std::to_string(l);
    Layer f;
    f.ln_attn_w = get(p + "_ln_attn.weight");
    f.ln_attn_b = get(p + "_ln_attn.bias");
    f.ln_ffn_w = get(p + "_ln_ffn.weight");
    f.ln_ffn_b = get(p + "_ln_ffn.bias");
    auto w = [&](const std::string& n) { return get(p + n + ".weight"); };
    auto b = [&](const std::string& n) { return get(p + n + ".bias"); };
    if (l + 1 < config_.fusion_layers) {
      f.qkv = PackedLinear(torch::cat({w("_attn_q"), w("_attn_k"), w("_attn_v")}, 0),
                           torch::cat({b("_attn_q"), b("_attn_k"), b("_attn_v")}, 0));
    } else {
      f.q = PackedLinear(w("_attn_q"), b("_attn_q"));
      f.kv = PackedLinear(torch::cat({w("_attn_k"), w("_attn_v")}, 0),
                          torch::cat({b("_attn_k"), b("_attn_v")}, 0));
    }
    f.out = PackedLinear(w("_attn_out"), b("_attn_out"));
    f.fc1 = PackedLinear(w("_ffn.0"), b("_ffn.0"));
    f.fc2 = PackedLinear(w("_ffn.3"), b("_ffn.3"));
    layers_.push_back(std::move(f));
  }
}

torch::Tensor FastFusion::forward(const torch::Tensor& frames) const {
  const auto b = frames.size(0), n = frames.size(1), p = frames.size(2), d = frames.size(3);
  GP_CHECK(n == config_.num_frames && p == config_.tokens_per_frame() && d == config_.fusion_dim,
           "FastFusion: frames must be [B,N,196,D]");
  const std::int64_t heads = config_.fusion_heads, hd = d / heads;
  auto x = (frames.to(torch::kBFloat16) + temporal_.view({1, n, 1, d})).reshape({b, n * p, d}).contiguous();
  for (std::size_t l = 0; l < layers_.size(); ++l) {
    const Layer& f = layers_[l];
    const auto h = at::layer_norm(x, {d}, f.ln_attn_w, f.ln_attn_b, 1e-5);  // [B,T,D]
    const auto t = x.size(1);
    if (l + 1 < layers_.size()) {
      const auto qkv = f.qkv.forward(h).view({b, t, 3, heads, hd}).permute({2, 0, 3, 1, 4});  // [3,B,H,T,hd]
      const auto o = at::scaled_dot_product_attention(qkv[0], qkv[1], qkv[2]);                // [B,H,T,hd]
      f.out.forward_add_(o.transpose(1, 2).reshape({b, t, d}), x);
    } else {
      // Only the newest frame's tokens reach the output (as GazePredictor::fuse).
      const auto q =
          f.q.forward(h.slice(1, (n - 1) * p).contiguous()).view({b, p, heads, hd}).transpose(1, 2);
      const auto kv = f.kv.forward(h).view({b, t, 2, heads, hd}).permute({2, 0, 3, 1, 4});  // [2,B,H,T,hd]
      const auto o = at::scaled_dot_product_attention(q, kv[0], kv[1]);                     // [B,H,P,hd]
      x = x.slice(1, (n - 1) * p).contiguous();
      f.out.forward_add_(o.transpose(1, 2).reshape({b, p, d}), x);
    }
    const auto y =
        f.fc1.forward(at::layer_norm(x, {d}, f.ln_ffn_w, f.ln_ffn_b, 1e-5), PackedLinear::Epilogue::kGelu);
    f.fc2.forward_add_(y, x);
  }
  return at::layer_norm(x, {d}, final_ln_w_, final_ln_b_, 1e-5);  // [B,196,D]
}

std::shared_ptr<ReducedPrecision> reduced_precision(PredictorRun& run, torch::Dtype dtype) {
  if (run.reduced && run.reduced->dtype == dtype) return run.reduced;
  GP_CHECK(!run.encoders.clip().vision.is_empty() && !run.head.is_empty(),
           "reduced_precision needs a loaded run");
  const torch::Device device = run.encoders.device();
  std::shared_ptr<const FastDecoder> decoder;
  std::shared_ptr<const FastFusion> fusion;
  if (dtype == torch::kBFloat16 && device.is_cpu()) {
    if (FastDecoder::supported(run.head->config())) decoder = std::make_shared<const FastDecoder>(run.head);
    if (FastFusion::supported(run.head->config())) fusion = std::make_shared<const FastFusion>(run.head);
  }
  run.reduced = std::make_shared<ReducedPrecision>(ReducedPrecision{
      dtype, run.encoders.fast_vision(dtype), copy_head(run.head, dtype, device), decoder, fusion});
  return run.reduced;
}

}  // namespace gp::model
