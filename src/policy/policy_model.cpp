#include "policy/policy_model.h"

#include <cmath>
#include <vector>

#include "core/error.h"
#include "model/module_weights.h"

namespace gp::policy {

namespace F = torch::nn::functional;

nlohmann::json PolicyConfig::to_json() const {
  return {
      {"head_size", head_size},
      {"wrist_width", wrist_width},
      {"wrist_height", wrist_height},
      {"patch", patch},
      {"wrist_patch", wrist_patch},
      {"dim", dim},
      {"heads", heads},
      {"spatial_channels", spatial_channels},
      {"spatial_out", spatial_out},
      {"wrist_out", wrist_out},
      {"keypoints", keypoints},
      {"wrist_keypoints", wrist_keypoints},
      {"trunk", trunk},
      {"horizon", horizon},
      {"state_dim", state_dim},
      {"action_dim", action_dim},
      {"text_width", text_width},
      {"delta_joints", delta_joints},
      {"film", film == Film::tokens ? nlohmann::json(film_name(film)) : nlohmann::json(film == Film::both)}};
}

const char* film_name(PolicyConfig::Film film) {
  switch (film) {
    case PolicyConfig::Film::none:
      return "none";
    case PolicyConfig::Film::both:
      return "both";
    case PolicyConfig::Film::tokens:
      return "tokens";
  }
  return "none";
}

PolicyConfig::Film film_from_name(const std::string& name) {
  for (auto f : {PolicyConfig::Film::none, PolicyConfig::Film::both, PolicyConfig::Film::tokens})
    if (name == film_name(f)) return f;
  throw UserError("policy config: 'film' must be none, both or tokens, got '" + name + "'");
}

PolicyConfig PolicyConfig::from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw UserError("policy config: expected a JSON object");
  PolicyConfig c;
  auto get = [&](const char* key, int& field, int minimum = 1) {
    if (!j.contains(key)) return;
    if (!j[key].is_number_integer())
      throw UserError(std::string("policy config: '") + key + "' must be an integer");
    field = j[key].get<int>();
    if (field < minimum)
      throw UserError(std::string("policy config: '") + key + "' must be >= " + std::to_string(minimum) +
                      ", got " + std::to_string(field));
  };
  get("head_size", c.head_size);
  get("wrist_width", c.wrist_width);
  get("wrist_height", c.wrist_height);
  get("patch", c.patch);
  get("wrist_patch", c.wrist_patch);
  get("dim", c.dim);
  get("heads", c.heads);
  get("spatial_channels", c.spatial_channels);
  get("spatial_out", c.spatial_out);
  get("wrist_out", c.wrist_out);
  // Absent in a run.json written before the keypoint readouts or FiLM existed: that network had none.
  c.keypoints = 0;
  c.wrist_keypoints = 0;
  c.film = Film::none;
  get("keypoints", c.keypoints, 0);
  get("wrist_keypoints", c.wrist_keypoints, 0);
  get("trunk", c.trunk);
  get("horizon", c.horizon);
  get("state_dim", c.state_dim);
  get("action_dim", c.action_dim);
  get("text_width", c.text_width);
  if (j.contains("delta_joints")) {
    if (!j["delta_joints"].is_boolean()) throw UserError("policy config: 'delta_joints' must be a boolean");
    c.delta_joints = j["delta_joints"].get<bool>();
  }
  if (j.contains("film")) {
    const auto& f = j["film"];
    if (f.is_boolean())
      c.film = f.get<bool>() ? Film::both : Film::none;
    else if (f.is_string())
      c.film = film_from_name(f.get<std::string>());
    else
      throw UserError("policy config: 'film' must be a boolean or a string");
  }
  if (c.head_size % (2 * c.patch) != 0)
    throw UserError("policy config: head_size " + std::to_string(c.head_size) +
                    " is not a multiple of 2 * patch (" + std::to_string(2 * c.patch) + ")");
  if (c.wrist_width % (2 * c.wrist_patch) != 0 || c.wrist_height % (2 * c.wrist_patch) != 0)
    throw UserError("policy config: wrist size " + std::to_string(c.wrist_width) + "x" +
                    std::to_string(c.wrist_height) + " is not a multiple of 2 * wrist_patch (" +
                    std::to_string(2 * c.wrist_patch) + ")");
  if (c.dim % c.heads != 0)
    throw UserError("policy config: dim " + std::to_string(c.dim) + " is not a multiple of heads " +
                    std::to_string(c.heads));
  return c;
}

namespace {

constexpr int kHeadChannels = 32;  // the first head conv's output channels

torch::nn::Conv2dOptions conv(int in, int out, int k, int s, int p = 0) {
  return torch::nn::Conv2dOptions(in, out, k).stride(s).padding(p);
}

torch::Tensor scale_image(const torch::Tensor& x) {
  if (x.scalar_type() == torch::kUInt8) return (x.to(torch::kFloat32) * (1.0 / 255.0) - 0.5) * 4.0;
  return x;
}

}  // namespace

VisuomotorPolicyImpl::VisuomotorPolicyImpl(PolicyConfig c) : config_(std::move(c)) {
  const int d = config_.dim, g = config_.grid();
  head1_ = register_module("head1", torch::nn::Conv2d(conv(3, kHeadChannels, config_.patch, config_.patch)));
  head2_ = register_module("head2", torch::nn::Conv2d(conv(kHeadChannels, d, 3, 2, 1)));
  head3_ = register_module("head3", torch::nn::Conv2d(conv(d, d, 3, 1, 1)));
  pos_ = register_parameter("pos", torch::randn({g * g, d}) * 0.02);
  ln_tokens_ = register_module("ln_tokens", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  text_proj_ = register_module("text_proj", torch::nn::Linear(config_.text_width, d));
  ln_text_ = register_module("ln_text", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  q_ = register_module("q", torch::nn::Linear(d, d));
  k_ = register_module("k", torch::nn::Linear(d, d));
  v_ = register_module("v", torch::nn::Linear(d, d));
  o_ = register_module("o", torch::nn::Linear(d, d));
  spatial_ = register_module("spatial", torch::nn::Conv2d(conv(d, config_.spatial_channels, 1, 1)));
  spatial_fc_ =
      register_module("spatial_fc", torch::nn::Linear(config_.spatial_channels * g * g, config_.spatial_out));
  const int wp = config_.wrist_patch;
  const int wcells = (config_.wrist_width / (2 * wp)) * (config_.wrist_height / (2 * wp));
  wl1_ = register_module("wl1", torch::nn::Conv2d(conv(3, 16, wp, wp)));
  wl2_ = register_module("wl2", torch::nn::Conv2d(conv(16, 32, 3, 2, 1)));
  wl_fc_ = register_module("wl_fc", torch::nn::Linear(32 * wcells, config_.wrist_out));
  wr1_ = register_module("wr1", torch::nn::Conv2d(conv(3, 16, wp, wp)));
  wr2_ = register_module("wr2", torch::nn::Conv2d(conv(16, 32, 3, 2, 1)));
  wr_fc_ = register_module("wr_fc", torch::nn::Linear(32 * wcells, config_.wrist_out));
  if (config_.keypoints > 0)
    head_kp_ = register_module("head_kp", torch::nn::Conv2d(conv(kHeadChannels, config_.keypoints, 3, 1, 1)));
  if (config_.wrist_keypoints > 0) {
    wl_kp_ = register_module("wl_kp", torch::nn::Conv2d(conv(16, config_.wrist_keypoints, 3, 1, 1)));
    wr_kp_ = register_module("wr_kp", torch::nn::Conv2d(conv(16, config_.wrist_keypoints, 3, 1, 1)));
  }
  if (config_.film != PolicyConfig::Film::none) {
    const int modulated = (config_.film == PolicyConfig::Film::both ? kHeadChannels : 0) + d;
    film_ = register_module("film", torch::nn::Linear(d, 2 * modulated));
    torch::NoGradGuard ng;
    film_->weight.zero_();
    film_->bias.zero_();
  }
  state_fc_ = register_module("state_fc", torch::nn::Linear(config_.state_dim, d));
  const int in = d + config_.spatial_out + 2 * config_.keypoints + 2 * config_.wrist_out +
                 4 * config_.wrist_keypoints + d + d;
  fc1_ = register_module("fc1", torch::nn::Linear(in, config_.trunk));
  fc2_ = register_module("fc2", torch::nn::Linear(config_.trunk, config_.trunk));
  out_ = register_module("out", torch::nn::Linear(config_.trunk, config_.horizon * config_.action_dim));
}

PolicyOutput VisuomotorPolicyImpl::forward(const torch::Tensor& head, const torch::Tensor& left,
                                           const torch::Tensor& right, const torch::Tensor& state,
                                           const torch::Tensor& text, const torch::Tensor& text_mask) {
  const std::int64_t b = head.size(0);
  const int d = config_.dim, nh = config_.heads, hd = d / nh;
  const auto mask = text_mask.to(torch::kBool);               // [B,T]
  const auto maskf = mask.to(torch::kFloat32).unsqueeze(-1);  // [B,T,1]
  const auto denom = maskf.sum(1).clamp_min(1.0);             // [B,1]
  auto t = ln_text_(text_proj_(text));                        // [B,T,D]
  const std::int64_t nt = t.size(1);
  auto text_pooled = (t * maskf).sum(1) / denom;  // [B,D]

  // FiLM's (gamma, beta) pairs, [B,C1|C1|D|D] (both) or [B,D|D] (tokens); map * (1 + gamma) + beta
  // per channel.
  const bool film_first = config_.film == PolicyConfig::Film::both;
  const auto film = !film_ ? std::vector<torch::Tensor>{}
                    : film_first
                        ? film_(text_pooled).split_with_sizes({kHeadChannels, kHeadChannels, d, d}, 1)
                        : film_(text_pooled).split_with_sizes({d, d}, 1);
  const auto modulate = [&](const torch::Tensor& map, std::size_t i) {
    return map * (1.0 + film[i].unsqueeze(-1).unsqueeze(-1)) + film[i + 1].unsqueeze(-1).unsqueeze(-1);
  };
  auto x1 = F::gelu(head1_(scale_image(head)));  // [B,C1,S/patch,S/patch]
  if (film_first) x1 = modulate(x1, 0);
  auto x = F::gelu(head3_(F::gelu(head2_(x1))));  // [B,D,G,G]
  if (film_) x = modulate(x, film_first ? 2 : 0);
  auto tokens = ln_tokens_(x.flatten(2).transpose(1, 2) + pos_);  // [B,G*G,D]
  const std::int64_t n = tokens.size(1);
  auto q = q_(t).view({b, nt, nh, hd}).transpose(1, 2);      // [B,H,T,hd]
  auto k = k_(tokens).view({b, n, nh, hd}).transpose(1, 2);  // [B,H,N,hd]
  auto v = v_(tokens).view({b, n, nh, hd}).transpose(1, 2);  // [B,H,N,hd]
  auto attn =
      torch::softmax(torch::matmul(q, k.transpose(-2, -1)) * (1.0 / std::sqrt(double(hd))), -1);  // [B,H,T,N]
  auto l2v_tok = o_(torch::matmul(attn, v).transpose(1, 2).reshape({b, nt, d}));                  // [B,T,D]
  auto l2v = (l2v_tok * maskf).sum(1) / denom;                                                    // [B,D]
  auto attention = (attn.mean(1) * maskf).sum(1) / denom;                                         // [B,N]

  auto spatial = F::gelu(spatial_fc_(F::gelu(spatial_(x)).flatten(1)));  // [B,spatial_out]
  const auto l1 = F::gelu(wl1_(scale_image(left)));
  const auto r1 = F::gelu(wr1_(scale_image(right)));
  auto wl = F::gelu(wl_fc_(F::gelu(wl2_(l1)).flatten(1)));
  auto wr = F::gelu(wr_fc_(F::gelu(wr2_(r1)).flatten(1)));
  auto s = F::gelu(state_fc_(state));
  std::vector<torch::Tensor> parts{l2v, spatial};
  if (head_kp_) parts.push_back(spatial_softmax(head_kp_(x1)));
  parts.push_back(wl);
  parts.push_back(wr);
  if (wl_kp_) {
    parts.push_back(spatial_softmax(wl_kp_(l1)));
    parts.push_back(spatial_softmax(wr_kp_(r1)));
  }
  parts.push_back(s);
  parts.push_back(text_pooled);
  auto h = torch::cat(parts, 1);
  h = F::gelu(fc1_(h));
  h = F::gelu(fc2_(h));
  auto actions = out_(h).view({b, config_.horizon, config_.action_dim});
  return {actions, attention};
}

std::int64_t VisuomotorPolicyImpl::parameter_count() const {
  std::int64_t n = 0;
  for (const auto& p : parameters()) n += p.numel();
  return n;
}

torch::Tensor spatial_softmax(const torch::Tensor& features) {
  const std::int64_t b = features.size(0), c = features.size(1), hgt = features.size(2), w = features.size(3);
  const auto opts = features.options();
  const auto axis = [&](std::int64_t n) {
    return n > 1 ? torch::linspace(-1.0, 1.0, n, opts) : torch::zeros({1}, opts);
  };
  const auto p = torch::softmax(features.reshape({b, c, hgt * w}), -1).view({b, c, hgt, w});
  const auto ex = (p.sum(2) * axis(w)).sum(-1);  // [B,C]
  const auto ey = (p.sum(3) * axis(hgt)).sum(-1);
  return torch::cat({ex, ey}, 1);
}

torch::Tensor delta_mask(const PolicyConfig& config) {
  auto m = torch::full({14}, config.delta_joints ? 1.0f : 0.0f);
  m[6] = 0.0f;
  m[13] = 0.0f;
  return m;
}

torch::Tensor chunk_l1_loss(const torch::Tensor& pred, const torch::Tensor& target) {
  return (pred - target).abs().mean();
}

torch::Tensor attention_kl_loss(const torch::Tensor& attention, const torch::Tensor& target) {
  const auto mass = target.sum(1);                    // [B]
  const auto valid = (mass > 0).to(torch::kFloat32);  // [B]
  const auto tgt = target / mass.clamp_min(1e-12).unsqueeze(1);
  const auto kl = (tgt * (tgt.clamp_min(1e-12).log() - attention.clamp_min(1e-12).log())).sum(1);  // [B]
  return (kl * valid).sum() / valid.sum().clamp_min(1.0);
}

void save_policy_weights(VisuomotorPolicy& model, const std::filesystem::path& path) {
  model::save_module_weights(*model, path, "policy weights");
}

void load_policy_weights(VisuomotorPolicy& model, const std::filesystem::path& path) {
  model::load_module_weights(*model, path, "policy weights");
}

}  // namespace gp::policy
