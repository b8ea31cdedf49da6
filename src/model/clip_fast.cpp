#include "model/clip_fast.h"

#include <cmath>

#include "core/error.h"

namespace gp::model {
namespace {

constexpr double kQuickGeluScale = 1.702;

}  // namespace

FastClipVision::FastClipVision(const ClipVisionModel& source, torch::Dtype dtype, torch::Device device,
                               bool allow_packed)
    : config_(source->config()), dtype_(dtype), device_(device) {
  torch::NoGradGuard no_grad;
  const auto& c = config_;
  const auto opts = torch::TensorOptions().dtype(dtype_).device(device_);
  auto copy = [&](const torch::Tensor& t) {
    return t.detach().to(opts, /*non_blocking=*/false, /*copy=*/true);
  };
  const auto& pe = source->embeddings;
  packed_ = allow_packed && dtype_ == torch::kBFloat16 && device_.is_cpu() && PackedLinear::supported() &&
            (c.num_channels * c.patch_size * c.patch_size) % 2 == 0 && c.hidden_size % 2 == 0 &&
            c.intermediate_size % 2 == 0;
  const auto patch_weight = pe->patch_embedding->weight.reshape({c.hidden_size, -1});  // [D, C*p*p]
  if (packed_) {
    patch_ = PackedLinear(patch_weight, {});
  } else {
    patch_w_ = copy(patch_weight.t().contiguous());
  }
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
    f.ln2_w = copy(l->layer_norm2->weight);
    f.ln2_b = copy(l->layer_norm2->bias);
    const auto qkv_w = torch::cat({a->q_proj->weight, a->k_proj->weight, a->v_proj->weight}, 0);
    const auto qkv_b = torch::cat({a->q_proj->bias, a->k_proj->bias, a->v_proj->bias}, 0);
    const double s = folded_quick_gelu_ ? kQuickGeluScale : 1.0;
    const auto fc1_w = l->mlp->fc1->weight.to(torch::kFloat32) * s;
    const auto fc1_b = l->mlp->fc1->bias.to(torch::kFloat32) * s;
    const auto fc2_w = l->mlp->fc2->weight.to(torch::kFloat32) / s;
    if (packed_) {
      // The folded weights are rounded to bf16 once, as in the unpacked copy.
      auto bf16 = [](const torch::Tensor& t) { return t.to(torch::kBFloat16); };
      f.qkv = PackedLinear(bf16(qkv_w), bf16(qkv_b));
      f.out = PackedLinear(bf16(a->out_proj->weight), bf16(a->out_proj->bias));
      f.fc1 = PackedLinear(bf16(fc1_w), bf16(fc1_b));
      f.fc2 = PackedLinear(bf16(fc2_w), bf16(l->mlp->fc2->bias));
    } else {
      f.qkv_w = copy(qkv_w);
      f.qkv_b = copy(qkv_b);
      f.out_w = copy(a->out_proj->weight);
      f.out_b = copy(a->out_proj->bias);
      f.fc1_w = copy(fc1_w);
      f.fc1_b = copy(fc1_b);
      f.fc2_w = copy(fc2_w);
      f.fc2_b = copy(l->mlp->fc2->bias);
    }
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
  const auto embedded = packed_ ? patch_.forward(patches.contiguous()) : at::mm(patches, patch_w_);
  auto h = torch::cat({class_emb_.view({1, 1, d}).expand({b, 1, d}), embedded.view({b, g * g, d})},
                      1);  // [B,T,D]
  h.add_(pos_emb_);
  h = at::layer_norm(h, {d}, pre_ln_w_, pre_ln_b_, eps);

  const double scale = 1.0 / std::sqrt(static_cast<double>(hd));
  for (const auto& l : layers_) {
    if (packed_) {
      forward_packed_layer(l, h);
      continue;
    }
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

void FastClipVision::forward_packed_layer(const Layer& l, torch::Tensor& h) const {
  const auto& c = config_;
  const auto b = h.size(0), t = h.size(1), d = h.size(2);
  const auto heads = c.num_attention_heads, hd = d / heads;
  const double eps = c.layer_norm_eps;
  const double scale = 1.0 / std::sqrt(static_cast<double>(hd));
  auto qkv = l.qkv.forward(at::layer_norm(h, {d}, l.ln1_w, l.ln1_b, eps))
                 .view({b, t, 3, heads, hd})
                 .permute({2, 0, 3, 1, 4});                                                  // [3,B,H,T,hd]
  auto o = at::scaled_dot_product_attention(qkv[0], qkv[1], qkv[2], {}, 0.0, false, scale);  // [B,H,T,hd]
  l.out.forward_add_(o.transpose(1, 2).reshape({b, t, d}), h);
  auto y = l.fc1.forward(at::layer_norm(h, {d}, l.ln2_w, l.ln2_b, eps),
                         folded_quick_gelu_ ? PackedLinear::Epilogue::kSilu : PackedLinear::Epilogue::kNone);
  if (!folded_quick_gelu_) at::gelu_(y, c.hidden_act == "gelu" ? "none" : "tanh");
  l.fc2.forward_add_(y, h);
}

}  // namespace gp::model
