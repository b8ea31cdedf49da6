#include "model/clip.h"

#include <ATen/CPUGeneratorImpl.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"

namespace gp::model {
namespace {

using nlohmann::json;

std::int64_t get_int(const json& j, const char* key, std::int64_t fallback, const std::string& what) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return fallback;
  if (!it->is_number_integer())
    throw UserError(what + ": field '" + key + "' must be an integer, got " + it->dump());
  return it->get<std::int64_t>();
}

double get_double(const json& j, const char* key, double fallback, const std::string& what) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return fallback;
  if (!it->is_number()) throw UserError(what + ": field '" + key + "' must be a number, got " + it->dump());
  return it->get<double>();
}

std::string get_string(const json& j, const char* key, const std::string& fallback, const std::string& what) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return fallback;
  if (!it->is_string()) throw UserError(what + ": field '" + key + "' must be a string, got " + it->dump());
  return it->get<std::string>();
}

void check_act(const std::string& act, const std::string& what) {
  if (act != "quick_gelu" && act != "gelu" && act != "gelu_new" && act != "gelu_pytorch_tanh") {
    throw UserError(what + ": unsupported hidden_act '" + act +
                    "' (quick_gelu, gelu, gelu_new, gelu_pytorch_tanh)");
  }
}

void check_positive(std::int64_t v, const std::string& field, const std::string& what) {
  if (v <= 0) throw UserError(what + ": field '" + field + "' must be positive, got " + std::to_string(v));
}

ClipVisionConfig parse_vision(const json& j, const std::string& what) {
  ClipVisionConfig c;
  const std::string w = what + " vision_config";
  c.hidden_size = get_int(j, "hidden_size", c.hidden_size, w);
  c.intermediate_size = get_int(j, "intermediate_size", c.intermediate_size, w);
  c.num_hidden_layers = get_int(j, "num_hidden_layers", c.num_hidden_layers, w);
  c.num_attention_heads = get_int(j, "num_attention_heads", c.num_attention_heads, w);
  c.num_channels = get_int(j, "num_channels", c.num_channels, w);
  c.image_size = get_int(j, "image_size", c.image_size, w);
  c.patch_size = get_int(j, "patch_size", c.patch_size, w);
  c.hidden_act = get_string(j, "hidden_act", c.hidden_act, w);
  c.layer_norm_eps = get_double(j, "layer_norm_eps", c.layer_norm_eps, w);
  for (auto [v, name] : {std::pair{c.hidden_size, "hidden_size"},
                         {c.intermediate_size, "intermediate_size"},
                         {c.num_hidden_layers, "num_hidden_layers"},
                         {c.num_attention_heads, "num_attention_heads"},
                         {c.num_channels, "num_channels"},
                         {c.image_size, "image_size"},
                         {c.patch_size, "patch_size"}}) {
    check_positive(v, name, w);
  }
  if (c.hidden_size % c.num_attention_heads != 0) {
    throw UserError(w + ": hidden_size " + std::to_string(c.hidden_size) +
                    " is not divisible by num_attention_heads " + std::to_string(c.num_attention_heads));
  }
  if (c.image_size % c.patch_size != 0) {
    throw UserError(w + ": image_size " + std::to_string(c.image_size) + " is not divisible by patch_size " +
                    std::to_string(c.patch_size));
  }
  check_act(c.hidden_act, w);
  return c;
}

ClipTextConfig parse_text(const json& j, const std::string& what) {
  ClipTextConfig c;
  const std::string w = what + " text_config";
  c.vocab_size = get_int(j, "vocab_size", c.vocab_size, w);
  c.hidden_size = get_int(j, "hidden_size", c.hidden_size, w);
  c.intermediate_size = get_int(j, "intermediate_size", c.intermediate_size, w);
  c.num_hidden_layers = get_int(j, "num_hidden_layers", c.num_hidden_layers, w);
  c.num_attention_heads = get_int(j, "num_attention_heads", c.num_attention_heads, w);
  c.max_position_embeddings = get_int(j, "max_position_embeddings", c.max_position_embeddings, w);
  c.hidden_act = get_string(j, "hidden_act", c.hidden_act, w);
  c.layer_norm_eps = get_double(j, "layer_norm_eps", c.layer_norm_eps, w);
  c.pad_token_id = get_int(j, "pad_token_id", c.pad_token_id, w);
  c.bos_token_id = get_int(j, "bos_token_id", c.bos_token_id, w);
  c.eos_token_id = get_int(j, "eos_token_id", c.eos_token_id, w);
  for (auto [v, name] : {std::pair{c.vocab_size, "vocab_size"},
                         {c.hidden_size, "hidden_size"},
                         {c.intermediate_size, "intermediate_size"},
                         {c.num_hidden_layers, "num_hidden_layers"},
                         {c.num_attention_heads, "num_attention_heads"},
                         {c.max_position_embeddings, "max_position_embeddings"}}) {
    check_positive(v, name, w);
  }
  if (c.hidden_size % c.num_attention_heads != 0) {
    throw UserError(w + ": hidden_size " + std::to_string(c.hidden_size) +
                    " is not divisible by num_attention_heads " + std::to_string(c.num_attention_heads));
  }
  check_act(c.hidden_act, w);
  return c;
}

json merged(const json& root, const char* key, const char* legacy_key, const std::string& what) {
  json out = json::object();
  for (const char* k : {key, legacy_key}) {
    auto it = root.find(k);
    if (it == root.end() || it->is_null()) continue;
    if (!it->is_object()) throw UserError(what + ": field '" + k + "' must be an object");
    for (auto f = it->begin(); f != it->end(); ++f) out[f.key()] = f.value();
  }
  return out;
}

torch::Tensor activation(const torch::Tensor& x, const std::string& act) {
  if (act == "quick_gelu") return x * torch::sigmoid(1.702 * x);
  if (act == "gelu") return torch::gelu(x);
  return torch::gelu(x, "tanh");
}

}  // namespace

ClipConfig parse_clip_config(const std::string& json_text, const std::string& what) {
  json root = json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (root.is_discarded() || !root.is_object()) throw UserError(what + ": not a JSON object");
  ClipConfig c;
  const std::string model_type = get_string(root, "model_type", "clip", what);
  if (model_type == "clip_vision_model") {
    c.vision = parse_vision(root, what);
    c.has_text = false;
  } else if (model_type == "clip_text_model") {
    c.text = parse_text(root, what);
    c.has_vision = false;
  } else if (model_type == "clip") {
    c.vision = parse_vision(merged(root, "vision_config", "vision_config_dict", what), what);
    c.text = parse_text(merged(root, "text_config", "text_config_dict", what), what);
    c.projection_dim = get_int(root, "projection_dim", c.projection_dim, what);
    c.logit_scale_init_value = get_double(root, "logit_scale_init_value", c.logit_scale_init_value, what);
    check_positive(c.projection_dim, "projection_dim", what);
  } else {
    throw UserError(what + ": model_type '" + model_type + "' is not a CLIP model");
  }
  return c;
}

ClipConfig load_clip_config(const std::filesystem::path& path) {
  std::filesystem::path file = std::filesystem::is_directory(path) ? path / "config.json" : path;
  std::ifstream in(file);
  if (!in) throw UserError(file.string() + ": cannot open config");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_clip_config(ss.str(), file.string());
}

std::string clip_config_to_json(const ClipConfig& c) {
  json v = {{"hidden_size", c.vision.hidden_size},
            {"intermediate_size", c.vision.intermediate_size},
            {"num_hidden_layers", c.vision.num_hidden_layers},
            {"num_attention_heads", c.vision.num_attention_heads},
            {"num_channels", c.vision.num_channels},
            {"image_size", c.vision.image_size},
            {"patch_size", c.vision.patch_size},
            {"hidden_act", c.vision.hidden_act},
            {"layer_norm_eps", c.vision.layer_norm_eps},
            {"projection_dim", c.projection_dim},
            {"model_type", "clip_vision_model"}};
  json t = {{"vocab_size", c.text.vocab_size},
            {"hidden_size", c.text.hidden_size},
            {"intermediate_size", c.text.intermediate_size},
            {"num_hidden_layers", c.text.num_hidden_layers},
            {"num_attention_heads", c.text.num_attention_heads},
            {"max_position_embeddings", c.text.max_position_embeddings},
            {"hidden_act", c.text.hidden_act},
            {"layer_norm_eps", c.text.layer_norm_eps},
            {"pad_token_id", c.text.pad_token_id},
            {"bos_token_id", c.text.bos_token_id},
            {"eos_token_id", c.text.eos_token_id},
            {"projection_dim", c.projection_dim},
            {"model_type", "clip_text_model"}};
  json root;
  if (c.has_vision && c.has_text) {
    root = {{"architectures", {"CLIPModel"}},
            {"model_type", "clip"},
            {"projection_dim", c.projection_dim},
            {"logit_scale_init_value", c.logit_scale_init_value},
            {"text_config", t},
            {"vision_config", v},
            {"torch_dtype", "float32"}};
  } else if (c.has_vision) {
    root = v;
    root["architectures"] = {"CLIPVisionModel"};
  } else {
    root = t;
    root["architectures"] = {"CLIPTextModel"};
  }
  return root.dump(2) + "\n";
}

ClipConfig tiny_clip_config() {
  ClipConfig c;
  c.vision.hidden_size = 32;
  c.vision.intermediate_size = 64;
  c.vision.num_hidden_layers = 2;
  c.vision.num_attention_heads = 4;
  c.vision.image_size = 32;
  c.vision.patch_size = 8;
  c.text.hidden_size = 32;
  c.text.intermediate_size = 64;
  c.text.num_hidden_layers = 2;
  c.text.num_attention_heads = 4;
  c.text.pad_token_id = 1;
  c.text.bos_token_id = 0;
  c.text.eos_token_id = 2;
  c.projection_dim = 16;
  return c;
}

ClipConfig vit_b16_config() {
  ClipConfig c;
  c.vision.patch_size = 16;
  c.text.pad_token_id = 1;
  c.text.bos_token_id = 0;
  c.text.eos_token_id = 2;
  c.projection_dim = 512;
  return c;
}

// --- modules ---------------------------------------------------------------------------------

ClipAttentionImpl::ClipAttentionImpl(std::int64_t hidden, std::int64_t heads) : heads_(heads) {
  k_proj = register_module("k_proj", torch::nn::Linear(hidden, hidden));
  v_proj = register_module("v_proj", torch::nn::Linear(hidden, hidden));
  q_proj = register_module("q_proj", torch::nn::Linear(hidden, hidden));
  out_proj = register_module("out_proj", torch::nn::Linear(hidden, hidden));
}

torch::Tensor ClipAttentionImpl::forward(const torch::Tensor& x, const torch::Tensor& mask, bool causal) {
  const auto b = x.size(0), t = x.size(1), d = x.size(2);
  const auto hd = d / heads_;
  auto split = [&](const torch::Tensor& y) {
    return y.view({b, t, heads_, hd}).transpose(1, 2);
  };  // [B, H, T, hd]
  auto q = split(q_proj(x));
  auto k = split(k_proj(x));
  auto v = split(v_proj(x));
  const double scale = 1.0 / std::sqrt(static_cast<double>(hd));
  torch::Tensor o;
  if (mask.defined()) {
    o = at::scaled_dot_product_attention(q, k, v, mask, 0.0, false, scale);
  } else {
    o = at::scaled_dot_product_attention(q, k, v, {}, 0.0, causal, scale);
  }
  o = o.transpose(1, 2).reshape({b, t, d});  // [B, T, D]
  return out_proj(o);
}

ClipMlpImpl::ClipMlpImpl(std::int64_t hidden, std::int64_t intermediate, std::string act)
    : act_(std::move(act)) {
  fc1 = register_module("fc1", torch::nn::Linear(hidden, intermediate));
  fc2 = register_module("fc2", torch::nn::Linear(intermediate, hidden));
}

torch::Tensor ClipMlpImpl::forward(const torch::Tensor& x) { return fc2(activation(fc1(x), act_)); }

ClipEncoderLayerImpl::ClipEncoderLayerImpl(std::int64_t hidden, std::int64_t intermediate, std::int64_t heads,
                                           const std::string& act, double eps) {
  self_attn = register_module("self_attn", ClipAttention(hidden, heads));
  layer_norm1 =
      register_module("layer_norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({hidden}).eps(eps)));
  mlp = register_module("mlp", ClipMlp(hidden, intermediate, act));
  layer_norm2 =
      register_module("layer_norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({hidden}).eps(eps)));
}

torch::Tensor ClipEncoderLayerImpl::forward(const torch::Tensor& x, const torch::Tensor& mask, bool causal) {
  auto h = x + self_attn(layer_norm1(x), mask, causal);
  return h + mlp(layer_norm2(h));
}

ClipEncoderImpl::ClipEncoderImpl(std::int64_t n, std::int64_t hidden, std::int64_t intermediate,
                                 std::int64_t heads, const std::string& act, double eps) {
  layers = register_module("layers", torch::nn::ModuleList());
  for (std::int64_t i = 0; i < n; ++i)
    layers->push_back(ClipEncoderLayer(hidden, intermediate, heads, act, eps));
}

torch::Tensor ClipEncoderImpl::forward(torch::Tensor x, const torch::Tensor& mask, bool causal) {
  for (const auto& layer : *layers) x = layer->as<ClipEncoderLayerImpl>()->forward(x, mask, causal);
  return x;
}

ClipVisionEmbeddingsImpl::ClipVisionEmbeddingsImpl(const ClipVisionConfig& c) {
  class_embedding = register_parameter("class_embedding", torch::zeros({c.hidden_size}));
  patch_embedding =
      register_module("patch_embedding",
                      torch::nn::Conv2d(torch::nn::Conv2dOptions(c.num_channels, c.hidden_size, c.patch_size)
                                            .stride(c.patch_size)
                                            .bias(false)));
  position_embedding =
      register_module("position_embedding", torch::nn::Embedding(c.num_positions(), c.hidden_size));
}

torch::Tensor ClipVisionEmbeddingsImpl::forward(const torch::Tensor& pixels) {
  const auto b = pixels.size(0);
  auto patches = patch_embedding(pixels).flatten(2).transpose(1, 2);                    // [B, P, D]
  auto cls = class_embedding.view({1, 1, -1}).expand({b, 1, class_embedding.size(0)});  // [B, 1, D]
  return torch::cat({cls, patches}, 1) + position_embedding->weight.unsqueeze(0);       // [B, 1+P, D]
}

ClipTextEmbeddingsImpl::ClipTextEmbeddingsImpl(const ClipTextConfig& c) {
  token_embedding = register_module("token_embedding", torch::nn::Embedding(c.vocab_size, c.hidden_size));
  position_embedding =
      register_module("position_embedding", torch::nn::Embedding(c.max_position_embeddings, c.hidden_size));
}

torch::Tensor ClipTextEmbeddingsImpl::forward(const torch::Tensor& ids) {
  const auto t = ids.size(1);
  return token_embedding(ids) + position_embedding->weight.slice(0, 0, t).unsqueeze(0);  // [B, T, D]
}

ClipVisionModelImpl::ClipVisionModelImpl(ClipVisionConfig config) : config_(std::move(config)) {
  const auto& c = config_;
  embeddings = register_module("embeddings", ClipVisionEmbeddings(c));
  pre_layrnorm = register_module(
      "pre_layrnorm",
      torch::nn::LayerNorm(torch::nn::LayerNormOptions({c.hidden_size}).eps(c.layer_norm_eps)));
  encoder = register_module("encoder", ClipEncoder(c.num_hidden_layers, c.hidden_size, c.intermediate_size,
                                                   c.num_attention_heads, c.hidden_act, c.layer_norm_eps));
  post_layernorm = register_module(
      "post_layernorm",
      torch::nn::LayerNorm(torch::nn::LayerNormOptions({c.hidden_size}).eps(c.layer_norm_eps)));
}

void check_pixel_values(const ClipVisionConfig& c, const torch::Tensor& pixel_values) {
  if (pixel_values.dim() != 4 || pixel_values.size(1) != c.num_channels ||
      pixel_values.size(2) != c.image_size || pixel_values.size(3) != c.image_size) {
    std::ostringstream os;
    os << "CLIP vision: pixel_values must be [B, " << c.num_channels << ", " << c.image_size << ", "
       << c.image_size << "], got " << pixel_values.sizes();
    throw UserError(os.str());
  }
}

ClipOutput ClipVisionModelImpl::forward(const torch::Tensor& pixel_values) {
  const auto& c = config_;
  check_pixel_values(c, pixel_values);
  const auto& w = embeddings->patch_embedding->weight;
  auto x = pixel_values.to(w.device(), w.scalar_type());
  auto h = pre_layrnorm(embeddings(x));             // [B, 1+P, D]
  auto last = encoder(h, torch::Tensor(), false);   // [B, 1+P, D]
  auto pooled = post_layernorm(last.select(1, 0));  // [B, D]
  return {last, pooled};
}

ClipTextModelImpl::ClipTextModelImpl(ClipTextConfig config) : config_(std::move(config)) {
  const auto& c = config_;
  embeddings = register_module("embeddings", ClipTextEmbeddings(c));
  encoder = register_module("encoder", ClipEncoder(c.num_hidden_layers, c.hidden_size, c.intermediate_size,
                                                   c.num_attention_heads, c.hidden_act, c.layer_norm_eps));
  final_layer_norm = register_module(
      "final_layer_norm",
      torch::nn::LayerNorm(torch::nn::LayerNormOptions({c.hidden_size}).eps(c.layer_norm_eps)));
}

ClipOutput ClipTextModelImpl::forward(const torch::Tensor& input_ids, const torch::Tensor& attention_mask) {
  const auto& c = config_;
  if (input_ids.dim() != 2 || input_ids.size(1) < 1 || input_ids.size(1) > c.max_position_embeddings ||
      input_ids.size(0) < 1) {
    std::ostringstream os;
    os << "CLIP text: input_ids must be [B, T] with 1 <= T <= " << c.max_position_embeddings << ", got "
       << input_ids.sizes();
    throw UserError(os.str());
  }
  if (input_ids.is_floating_point() || input_ids.is_complex())
    throw UserError("CLIP text: input_ids must be integers");
  const auto device = embeddings->token_embedding->weight.device();
  auto ids = input_ids.to(device, torch::kLong);  // [B, T]
  const auto lo = ids.min().item<std::int64_t>(), hi = ids.max().item<std::int64_t>();
  if (lo < 0 || hi >= c.vocab_size) {
    throw UserError("CLIP text: token id " + std::to_string(lo < 0 ? lo : hi) +
                    " outside the vocabulary [0, " + std::to_string(c.vocab_size) + ")");
  }
  const auto b = ids.size(0), t = ids.size(1);
  auto h = embeddings(ids);  // [B, T, D]
  torch::Tensor mask;
  if (attention_mask.defined()) {
    if (attention_mask.sizes() != ids.sizes())
      throw UserError("CLIP text: attention_mask must have input_ids' shape");
    auto keys = attention_mask.to(device).ne(0).view({b, 1, 1, t});  // [B, 1, 1, T]
    auto causal =
        torch::ones({t, t}, torch::TensorOptions().dtype(torch::kBool).device(device)).tril();  // [T, T]
    mask = keys.logical_and(causal.view({1, 1, t, t}));  // [B, 1, T, T]
  }
  auto last = final_layer_norm(encoder(h, mask, true));  // [B, T, D]
  torch::Tensor idx;
  if (c.eos_token_id == 2) {
    idx = ids.to(torch::kInt).argmax(-1);
  } else {
    idx = ids.eq(c.eos_token_id).to(torch::kInt).argmax(-1);
  }
  auto pooled = last.index({torch::arange(b, ids.options()), idx});  // [B, D]
  return {last, pooled};
}

// --- ClipEncoders ------------------------------------------------------------------------------

std::vector<std::pair<std::string, torch::Tensor>> ClipEncoders::named_tensors() const {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  if (vision) {
    for (const auto& p : vision->named_parameters(true))
      out.emplace_back("vision_model." + p.key(), p.value());
  }
  if (text) {
    for (const auto& p : text->named_parameters(true)) out.emplace_back("text_model." + p.key(), p.value());
  }
  if (visual_projection) out.emplace_back("visual_projection.weight", visual_projection->weight);
  if (text_projection) out.emplace_back("text_projection.weight", text_projection->weight);
  if (logit_scale.defined()) out.emplace_back("logit_scale", logit_scale);
  return out;
}

void ClipEncoders::to(torch::Device device, torch::Dtype dtype) {
  if (vision) vision->to(device, dtype);
  if (text) text->to(device, dtype);
  if (visual_projection) visual_projection->to(device, dtype);
  if (text_projection) text_projection->to(device, dtype);
  if (logit_scale.defined()) logit_scale = logit_scale.to(device, dtype);
}

void ClipEncoders::eval() {
  if (vision) vision->eval();
  if (text) text->eval();
  if (visual_projection) visual_projection->eval();
  if (text_projection) text_projection->eval();
}

ClipEncoders make_random_clip(const ClipConfig& config, std::uint64_t seed, bool with_projections) {
  ClipEncoders e;
  e.config = config;
  if (config.has_vision) e.vision = ClipVisionModel(config.vision);
  if (config.has_text) e.text = ClipTextModel(config.text);
  if (with_projections && config.has_vision && config.has_text) {
    e.visual_projection = torch::nn::Linear(
        torch::nn::LinearOptions(config.vision.hidden_size, config.projection_dim).bias(false));
    e.text_projection = torch::nn::Linear(
        torch::nn::LinearOptions(config.text.hidden_size, config.projection_dim).bias(false));
    e.logit_scale = torch::full({}, config.logit_scale_init_value);
  }
  auto gen = at::detail::createCPUGenerator(seed);
  torch::NoGradGuard no_grad;
  for (auto& [name, t] : e.named_tensors()) {
    if (name == "logit_scale") continue;
    const bool is_norm = name.find("layer_norm") != std::string::npos ||
                         name.find("layrnorm") != std::string::npos ||
                         name.find("layernorm") != std::string::npos;
    if (is_norm) {
      t.copy_(name.ends_with(".weight") ? torch::ones_like(t) : torch::zeros_like(t));
    } else if (name.ends_with(".bias")) {
      t.zero_();
    } else {
      const double std =
          name.ends_with("class_embedding") ? 1.0 / std::sqrt(static_cast<double>(t.size(0))) : 0.02;
      t.copy_(at::randn(t.sizes(), gen, t.options()) * std);
    }
  }
  e.eval();
  return e;
}

}  // namespace gp::model
