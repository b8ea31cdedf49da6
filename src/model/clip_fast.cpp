#include "model/clip_fast.h"

#include <cmath>

#include "core/error.h"

namespace gp::model {
namespace {

constexpr double kQuickGeluScale = 1.702;

}  // namespace

FastClipVision::FastClipVision(const ClipVisionModel& source, torch::Dtype dtype, torch::Device device)
    : config_(source->config()), dtype_(dtype), device_(device) {
  torch::NoGradGuard no_grad;
  const auto& c = config_;
  const auto opts = torch::TensorOptions().dtype(dtype_).device(device_);
  auto copy = [&](const torch::Tensor& t) {
    return t.detach().to(opts, /*non_blocking=*/false, /*copy=*/true);
  };
  const auto& pe = source->embeddings;
  patch_w_ = copy(pe->patch_embedding->weight.reshape({c.hidden_size, -1}).t().contiguous());
  class_emb_ = copy(pe->class_embedding);
  pos_emb_ = copy(pe->position_embedding->weight);
  pre_ln_w_ = copy(source->pre_layrnorm->weight);
  pre_ln_b_ = copy(source->pre_layrnorm->bias);
  folded_quick_gelu_ = c.hidden_act == "quick_gelu";
  for (const auto& module : *source->encoder->layers) {
    const auto* l = module->as<ClipEncoderLayerImpl>();
    const auto& a = l->self_attn;
    Layer f;
    f.ln1_w = copy(l->layer_norm1->weight);
    f.ln1_b = copy(l->layer_norm1->bias);
    f.qkv_w = copy(torch::cat({a->q_proj->weight, a->k_proj->weight, a->v_proj->weight}, 0));
    f.qkv_b = copy(torch::cat({a->q_proj->bias, a->k_proj->bias, a->v_proj->bias}, 0));
    f.out_w = copy(a->out_proj->weight);
    f.out_b = copy(a->out_proj->bias);
    f.ln2_w = copy(l->layer_norm2->weight);
    f.ln2_b = copy(l->layer_norm2->bias);
    const double s = folded_quick_gelu_ ? kQuickGeluScale : 1.0;
    f.fc1_w = copy(l->mlp->fc1->weight.to(torch::kFloat32) * s);
    f.fc1_b = copy(l->mlp->fc1->bias.to(torch::kFloat32) * s);
    f.fc2_w = copy(l->mlp->fc2->weight.to(torch::kFloat32) / s);
    f.fc2_b = copy(l->mlp->fc2->bias);
    layers_.push_back(std::move(f));
  }
}

torch::Tensor FastClipVision::forward(const torch::Tensor& pixel_values) const {
  const auto& c = config_;
  check_pixel_values(c, pixel_values);
  const auto b = pixel_values.size(0);
  const auto g = c.image_size / c.patch_size, p = c.patch_size, d = c.hidden_size;
  const auto t = 1 + g * g;
  const auto heads = c.num_attention_heads, hd = d / heads;
  const double eps = c.layer_norm_eps;

  auto x = pixel_values.to(device_, dtype_);
  auto patches = x.reshape({b, c.num_channels, g, p, g, p})
                     .permute({0, 2, 4, 1, 3, 5})
                     .reshape({b * g * g, c.num_channels * p * p});  // [B*P, C*p*p]
  auto h = torch::cat(
      {class_emb_.view({1, 1, d}).expand({b, 1, d}), at::mm(patches, patch_w_).view({b, g * g, d})},
      1);  // [B,T,D]
  h.add_(pos_emb_);
  h = at::layer_norm(h, {d}, pre_ln_w_, pre_ln_b_, eps);

  const double scale = 1.0 / std::sqrt(static_cast<double>(hd));
  for (const auto& l : layers_) {
    auto y = at::layer_norm(h, {d}, l.ln1_w, l.ln1_b, eps);
    auto qkv =
        at::linear(y, l.qkv_w, l.qkv_b).view({b, t, 3, heads, hd}).permute({2, 0, 3, 1, 4});   // [3,B,H,T,hd]
    auto o = at::scaled_dot_product_attention(qkv[0], qkv[1], qkv[2], {}, 0.0, false, scale);  // [B,H,T,hd]
    h.add_(at::linear(o.transpose(1, 2).reshape({b, t, d}), l.out_w, l.out_b));
    y = at::linear(at::layer_norm(h, {d}, l.ln2_w, l.ln2_b, eps), l.fc1_w, l.fc1_b);  // [B,T,I]
    if (folded_quick_gelu_) {
      at::silu_(y);
    } else if (c.hidden_act == "gelu") {
      at::gelu_(y);
    } else {
      at::gelu_(y, "tanh");
    }
    h.add_(at::linear(y, l.fc2_w, l.fc2_b));
  }
  return h;
}

}  // namespace gp::model
