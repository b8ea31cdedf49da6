#include "model/predictor.h"

#include <unistd.h>

#include <string>

#include "core/error.h"
#include "model/module_weights.h"

namespace gp::model {

nlohmann::json PredictorConfig::to_json() const {
  return {{"vision_width", vision_width},
          {"text_width", text_width},
          {"grid", grid},
          {"num_frames", num_frames},
          {"fusion_dim", fusion_dim},
          {"cond_heads", cond_heads},
          {"cond_ffn", cond_ffn},
          {"fusion_layers", fusion_layers},
          {"fusion_heads", fusion_heads},
          {"fusion_ffn", fusion_ffn},
          {"upsampler_channels", upsampler_channels},
          {"dropout", dropout}};
}

PredictorConfig PredictorConfig::from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw UserError("predictor config: expected a JSON object");
  PredictorConfig c;
  auto get_int = [&](const char* key, int& out) {
    if (!j.contains(key)) return;
    if (!j[key].is_number_integer() || j[key].get<int>() <= 0)
      throw UserError(std::string("predictor config: field '") + key + "' must be a positive integer, got " +
                      j[key].dump());
    out = j[key].get<int>();
  };
  get_int("vision_width", c.vision_width);
  get_int("text_width", c.text_width);
  get_int("grid", c.grid);
  get_int("num_frames", c.num_frames);
  get_int("fusion_dim", c.fusion_dim);
  get_int("cond_heads", c.cond_heads);
  get_int("cond_ffn", c.cond_ffn);
  get_int("fusion_layers", c.fusion_layers);
  get_int("fusion_heads", c.fusion_heads);
  get_int("fusion_ffn", c.fusion_ffn);
  if (j.contains("upsampler_channels")) {
    const auto& u = j["upsampler_channels"];
    if (!u.is_array() || u.empty())
      throw UserError("predictor config: 'upsampler_channels' must be a non-empty list");
    c.upsampler_channels.clear();
    for (const auto& v : u) {
      if (!v.is_number_integer() || v.get<int>() <= 0)
        throw UserError("predictor config: 'upsampler_channels' entries must be positive integers, got " +
                        v.dump());
      c.upsampler_channels.push_back(v.get<int>());
    }
  }
  if (j.contains("dropout")) {
    if (!j["dropout"].is_number() || j["dropout"].get<double>() < 0 || j["dropout"].get<double>() >= 1)
      throw UserError("predictor config: 'dropout' must be in [0,1), got " + j["dropout"].dump());
    c.dropout = j["dropout"].get<double>();
  }
  if (c.fusion_dim % c.cond_heads != 0 || c.fusion_dim % c.fusion_heads != 0)
    throw UserError("predictor config: fusion_dim " + std::to_string(c.fusion_dim) +
                    " is not divisible by the head counts");
  return c;
}

GazePredictorImpl::Attention GazePredictorImpl::make_attention(const std::string& prefix, int dim) {
  Attention a;
  a.q = register_module(prefix + "_q", torch::nn::Linear(dim, dim));
  a.k = register_module(prefix + "_k", torch::nn::Linear(dim, dim));
  a.v = register_module(prefix + "_v", torch::nn::Linear(dim, dim));
  a.out = register_module(prefix + "_out", torch::nn::Linear(dim, dim));
  return a;
}

torch::nn::Sequential GazePredictorImpl::make_ffn(const std::string& name, int dim, int hidden) {
  return register_module(
      name, torch::nn::Sequential(torch::nn::Linear(dim, hidden), torch::nn::GELU(),
                                  torch::nn::Dropout(config_.dropout), torch::nn::Linear(hidden, dim)));
}

GazePredictorImpl::GazePredictorImpl(PredictorConfig config) : config_(std::move(config)) {
  const int d = config_.fusion_dim;
  vision_proj_ = register_module("vision_proj", torch::nn::Linear(config_.vision_width, d));
  text_proj_ = register_module("text_proj", torch::nn::Linear(config_.text_width, d));
  cross_ = make_attention("cross_attn", d);
  cross_ln_q_ = register_module("cross_ln_q", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  cross_ln_kv_ = register_module("cross_ln_kv", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  cross_ln_ffn_ = register_module("cross_ln_ffn", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  cross_ffn_ = make_ffn("cross_ffn", d, config_.cond_ffn);
  temporal_emb_ = register_parameter("temporal_emb", torch::randn({config_.num_frames, d}) * 0.02);
  for (int l = 0; l < config_.fusion_layers; ++l) {
    const std::string p = "fusion" + std::to_string(l);
    self_.push_back(make_attention(p + "_attn", d));
    self_ln_attn_.push_back(
        register_module(p + "_ln_attn", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d}))));
    self_ln_ffn_.push_back(
        register_module(p + "_ln_ffn", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d}))));
    self_ffn_.push_back(make_ffn(p + "_ffn", d, config_.fusion_ffn));
  }
  final_ln_ = register_module("final_ln", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  torch::nn::Sequential up;
  int in = d;
  for (int c : config_.upsampler_channels) {
    up->push_back(torch::nn::ConvTranspose2d(torch::nn::ConvTranspose2dOptions(in, c, 2).stride(2)));
    up->push_back(torch::nn::GELU());
    in = c;
  }
  up->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(in, 1, 3).padding(1)));
  upsampler_ = register_module("upsampler", up);
}

torch::Tensor GazePredictorImpl::attend(Attention& a, int heads, const torch::Tensor& x,
                                        const torch::Tensor& kv, const torch::Tensor& key_mask) {
  const auto b = x.size(0), lq = x.size(1), lk = kv.size(1), d = x.size(2);
  const auto hd = d / heads;
  auto q = a.q(x).view({b, lq, heads, hd}).transpose(1, 2);   // [B,H,Lq,hd]
  auto k = a.k(kv).view({b, lk, heads, hd}).transpose(1, 2);  // [B,H,Lk,hd]
  auto v = a.v(kv).view({b, lk, heads, hd}).transpose(1, 2);  // [B,H,Lk,hd]
  std::optional<torch::Tensor> mask;
  if (key_mask.defined()) mask = key_mask.to(torch::kBool).view({b, 1, 1, lk});  // [B,1,1,Lk]
  auto o = at::scaled_dot_product_attention(q, k, v, mask, is_training() ? config_.dropout : 0.0);
  return a.out(o.transpose(1, 2).reshape({b, lq, d}));  // [B,Lq,D]
}

torch::Tensor GazePredictorImpl::condition_frame(const torch::Tensor& vision_tokens,
                                                 const torch::Tensor& text_tokens,
                                                 const torch::Tensor& text_mask) {
  const int p = config_.tokens_per_frame();
  GP_CHECK(vision_tokens.dim() == 3 && text_tokens.dim() == 3 && text_mask.dim() == 2,
           "condition_frame ranks");
  auto vt = vision_tokens;
  if (vt.size(1) == p + 1) vt = vt.slice(1, 1);  // drop CLS: [B,196,Dv]
  GP_CHECK(vt.size(1) == p, "condition_frame: vision token count");
  auto x = vision_proj_(vt);         // [B,196,D]
  auto t = text_proj_(text_tokens);  // [B,T,D]
  x = x + attend(cross_, config_.cond_heads, cross_ln_q_(x), cross_ln_kv_(t), text_mask);
  x = x + cross_ffn_->forward(cross_ln_ffn_(x));
  return x;  // [B,196,D]
}

torch::Tensor GazePredictorImpl::fuse_and_decode(const torch::Tensor& frames) { return decode(fuse(frames)); }

torch::Tensor GazePredictorImpl::fuse(const torch::Tensor& frames) {
  const auto b = frames.size(0), n = frames.size(1), p = frames.size(2), d = frames.size(3);
  GP_CHECK(n == config_.num_frames && p == config_.tokens_per_frame() && d == config_.fusion_dim,
           "fuse_and_decode: frames must be [B,N,196,D]");
  auto x = (frames + temporal_emb_.view({1, n, 1, d})).reshape({b, n * p, d});  // [B,N*196,D]
  const torch::Tensor no_mask;
  for (std::size_t l = 0; l < self_.size(); ++l) {
    auto h = self_ln_attn_[l](x);
    // Only the newest frame's tokens reach the output, so the last layer computes its queries
    // and FFN for those alone (the same values: each query's attention and FFN are per token).
    if (l + 1 == self_.size()) {
      x = x.slice(1, (n - 1) * p) +
          attend(self_[l], config_.fusion_heads, h.slice(1, (n - 1) * p), h, no_mask);
    } else {
      x = x + attend(self_[l], config_.fusion_heads, h, h, no_mask);
    }
    x = x + self_ffn_[l]->forward(self_ln_ffn_[l](x));
  }
  if (x.size(1) != p) x = x.slice(1, (n - 1) * p);  // no fusion layers
  return final_ln_(x);                              // [B,196,D]
}

torch::Tensor GazePredictorImpl::decode(const torch::Tensor& x) {
  const auto b = x.size(0), d = x.size(2);
  auto map = x.transpose(1, 2).reshape({b, d, config_.grid, config_.grid});  // [B,D,14,14]
  // Channels-last lets oneDNN's convolutions skip their layout reorders (inference only, so
  // training keeps the kernels its runs were measured with).
  if (!is_training()) map = map.contiguous(torch::MemoryFormat::ChannelsLast);
  // Each stage runs in its own weights' dtype, so a reduced-precision copy can keep its last
  // convolution (the logits) in float32 (copy_head, model/reduced_precision.h).
  torch::Tensor y = map;
  for (auto& stage : *upsampler_) {
    if (const auto* conv = stage.ptr()->as<torch::nn::Conv2dImpl>()) y = y.to(conv->weight.scalar_type());
    y = stage.forward(y);
  }
  return y.squeeze(1).contiguous();  // [B,224,224]
}

torch::Tensor GazePredictorImpl::forward(const torch::Tensor& vision_tokens, const torch::Tensor& text_tokens,
                                         const torch::Tensor& text_mask) {
  GP_CHECK(vision_tokens.dim() == 4, "forward: vision tokens must be [B,N,P,Dv]");
  const auto b = vision_tokens.size(0), n = vision_tokens.size(1);
  auto flat = vision_tokens.flatten(0, 1);         // [B*N,P,Dv]
  auto txt = text_tokens.repeat_interleave(n, 0);  // [B*N,T,Dt]
  auto msk = text_mask.repeat_interleave(n, 0);    // [B*N,T]
  auto cond = condition_frame(flat, txt, msk);     // [B*N,196,D]
  return fuse_and_decode(cond.view({b, n, cond.size(1), cond.size(2)}));
}

std::int64_t GazePredictorImpl::parameter_count() const {
  std::int64_t total = 0;
  for (const auto& p : parameters())
    if (p.requires_grad()) total += p.numel();
  return total;
}

std::int64_t predictor_parameter_count(const PredictorConfig& config) {
  GazePredictor m(config);
  return m->parameter_count();
}

void save_predictor_weights(GazePredictor& model, const std::filesystem::path& path) {
  save_module_weights(*model, path, "predictor weights");
}

void load_predictor_weights(GazePredictor& model, const std::filesystem::path& path) {
  load_module_weights(*model, path, "predictor weights");
}

}  // namespace gp::model
