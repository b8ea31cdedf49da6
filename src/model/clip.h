#pragma once
// CLIP vision and text towers (Hugging Face `transformers` CLIPVisionTransformer /
// CLIPTextTransformer, 4.57), as libtorch modules whose registered parameter names are the HF
// checkpoint keys below the "vision_model." / "text_model." prefixes, e.g.
//   vision_model.embeddings.patch_embedding.weight        [D, C, p, p]
//   vision_model.embeddings.class_embedding               [D]
//   vision_model.encoder.layers.0.self_attn.q_proj.weight [D, D]
//   text_model.final_layer_norm.weight                    [Dt]
// so a checkpoint loads with one loop over named_parameters() (see checkpoint.h).
//
// Numerics (docs/model.md): pre-LN encoder layers h += attn(ln1(h)); h += mlp(ln2(h));
// attention scale head_dim^-0.5 through scaled_dot_product_attention; activation from the
// config (quick_gelu = x * sigmoid(1.702 x), gelu, gelu_new). Vision: last_hidden_state is
// the raw encoder output for all 1 + P tokens (NOT post-normed); pooled =
// post_layernorm(last_hidden_state[:, 0]). Text: last_hidden_state IS final-layer-normed;
// pooled = the state at the end-of-text position: when text.eos_token_id == 2 (the legacy
// value in openai's config.json) the position of the largest id (argmax, first on ties),
// otherwise the first position whose id == eos_token_id (argmax of the match, 0 if none),
// exactly as transformers 4.57.3 does.
//
// Devices and dtypes: modules run on any device/dtype they are moved to (module->to(device,
// dtype)); inputs are cast to the module's dtype. Call under torch::InferenceMode or
// torch::NoGradGuard for inference. A module is not safe for concurrent forward calls that
// also move it; concurrent forward calls alone are fine.

#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace gp::model {

struct ClipVisionConfig {
  std::int64_t hidden_size = 768;
  std::int64_t intermediate_size = 3072;
  std::int64_t num_hidden_layers = 12;
  std::int64_t num_attention_heads = 12;
  std::int64_t num_channels = 3;
  std::int64_t image_size = 224;
  std::int64_t patch_size = 32;  // the HF class default; openai/clip-vit-base-patch16 sets 16
  std::string hidden_act = "quick_gelu";
  double layer_norm_eps = 1e-5;

  std::int64_t num_patches() const { return (image_size / patch_size) * (image_size / patch_size); }
  std::int64_t num_positions() const { return num_patches() + 1; }
};

struct ClipTextConfig {
  std::int64_t vocab_size = 49408;
  std::int64_t hidden_size = 512;
  std::int64_t intermediate_size = 2048;
  std::int64_t num_hidden_layers = 12;
  std::int64_t num_attention_heads = 8;
  std::int64_t max_position_embeddings = 77;
  std::string hidden_act = "quick_gelu";
  double layer_norm_eps = 1e-5;
  std::int64_t pad_token_id = 1;
  std::int64_t bos_token_id = 49406;
  std::int64_t eos_token_id = 49407;
};

struct ClipConfig {
  ClipVisionConfig vision;
  ClipTextConfig text;
  bool has_vision = true;  // false for a text-only config (model_type clip_text_model)
  bool has_text = true;    // false for a vision-only config (model_type clip_vision_model)
  std::int64_t projection_dim = 512;
  double logit_scale_init_value = 2.6592;
};

// Reads config.json (a file, or a directory holding one). Accepts CLIPConfig files
// ("text_config"/"vision_config", and the legacy "text_config_dict"/"vision_config_dict",
// which take precedence as in transformers), and CLIPVisionConfig / CLIPTextConfig files
// (model_type clip_vision_model / clip_text_model). Absent fields take the transformers class
// defaults. UserError naming the file and field on bad values (non-positive sizes,
// hidden_size not divisible by heads, image_size not divisible by patch_size, unknown act).
ClipConfig load_clip_config(const std::filesystem::path& path);
ClipConfig parse_clip_config(const std::string& json_text, const std::string& what);
// The config.json that transformers writes for this config (CLIPConfig layout).
std::string clip_config_to_json(const ClipConfig& config);

// A small model for tests: vision width 32, 2 layers, 4 heads, patch 8, image 32; text width
// 32, 2 layers, 4 heads, vocab 49408, 77 positions; eos_token_id 2 (openai's legacy value).
ClipConfig tiny_clip_config();
// The exact openai/clip-vit-base-patch16 shapes (usable with random weights), including its
// config.json's legacy pad 1 / bos 0 / eos 2 ids.
ClipConfig vit_b16_config();

// gp::UserError unless pixel_values is [B, num_channels, image_size, image_size].
void check_pixel_values(const ClipVisionConfig& config, const torch::Tensor& pixel_values);

struct ClipOutput {
  torch::Tensor last_hidden_state;  // vision [B, 1+P, D]; text [B, T, D]
  torch::Tensor pooled;             // [B, D]
};

// --- building blocks (names mirror HF) --------------------------------------------------

class ClipAttentionImpl : public torch::nn::Module {
 public:
  ClipAttentionImpl(std::int64_t hidden, std::int64_t heads);
  // x [B, T, D]; mask: undefined, or additive float [B or 1, 1, T, T]; causal adds the
  // upper-triangle mask. Returns [B, T, D].
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& mask, bool causal);
  torch::nn::Linear k_proj{nullptr}, v_proj{nullptr}, q_proj{nullptr}, out_proj{nullptr};

 private:
  std::int64_t heads_;
};
TORCH_MODULE(ClipAttention);

class ClipMlpImpl : public torch::nn::Module {
 public:
  ClipMlpImpl(std::int64_t hidden, std::int64_t intermediate, std::string act);
  torch::Tensor forward(const torch::Tensor& x);  // [B, T, D] -> [B, T, D]
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};

 private:
  std::string act_;
};
TORCH_MODULE(ClipMlp);

class ClipEncoderLayerImpl : public torch::nn::Module {
 public:
  ClipEncoderLayerImpl(std::int64_t hidden, std::int64_t intermediate, std::int64_t heads,
                       const std::string& act, double eps);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& mask, bool causal);
  ClipAttention self_attn{nullptr};
  torch::nn::LayerNorm layer_norm1{nullptr};
  ClipMlp mlp{nullptr};
  torch::nn::LayerNorm layer_norm2{nullptr};
};
TORCH_MODULE(ClipEncoderLayer);

class ClipEncoderImpl : public torch::nn::Module {
 public:
  ClipEncoderImpl(std::int64_t layers, std::int64_t hidden, std::int64_t intermediate, std::int64_t heads,
                  const std::string& act, double eps);
  torch::Tensor forward(torch::Tensor x, const torch::Tensor& mask, bool causal);
  torch::nn::ModuleList layers{nullptr};
};
TORCH_MODULE(ClipEncoder);

class ClipVisionEmbeddingsImpl : public torch::nn::Module {
 public:
  explicit ClipVisionEmbeddingsImpl(const ClipVisionConfig& c);
  torch::Tensor forward(const torch::Tensor& pixels);  // [B, C, S, S] -> [B, 1+P, D]
  torch::Tensor class_embedding;                       // [D]
  torch::nn::Conv2d patch_embedding{nullptr};          // stride p, no bias
  torch::nn::Embedding position_embedding{nullptr};    // [1+P, D]
};
TORCH_MODULE(ClipVisionEmbeddings);

class ClipTextEmbeddingsImpl : public torch::nn::Module {
 public:
  explicit ClipTextEmbeddingsImpl(const ClipTextConfig& c);
  torch::Tensor forward(const torch::Tensor& input_ids);  // [B, T] int64 -> [B, T, D]
  torch::nn::Embedding token_embedding{nullptr};
  torch::nn::Embedding position_embedding{nullptr};
};
TORCH_MODULE(ClipTextEmbeddings);

// --- towers --------------------------------------------------------------------------------

// HF CLIPVisionTransformer (the module under "vision_model.").
class ClipVisionModelImpl : public torch::nn::Module {
 public:
  explicit ClipVisionModelImpl(ClipVisionConfig config);
  // pixel_values [B, C, image_size, image_size], normalised (see preprocess.h); any float
  // dtype (cast to the module's). UserError on a wrong shape.
  ClipOutput forward(const torch::Tensor& pixel_values);
  const ClipVisionConfig& config() const { return config_; }

  ClipVisionEmbeddings embeddings{nullptr};
  torch::nn::LayerNorm pre_layrnorm{nullptr};  // sic, as in HF
  ClipEncoder encoder{nullptr};
  torch::nn::LayerNorm post_layernorm{nullptr};

 private:
  ClipVisionConfig config_;
};
TORCH_MODULE(ClipVisionModel);

// HF CLIPTextTransformer (the module under "text_model.").
class ClipTextModelImpl : public torch::nn::Module {
 public:
  explicit ClipTextModelImpl(ClipTextConfig config);
  // input_ids [B, T] integer, T <= max_position_embeddings; attention_mask optional [B, T]
  // (1 = token, 0 = padding), combined with the causal mask as transformers does. UserError on
  // a bad shape or an id outside the vocabulary.
  ClipOutput forward(const torch::Tensor& input_ids, const torch::Tensor& attention_mask = {});
  const ClipTextConfig& config() const { return config_; }

  ClipTextEmbeddings embeddings{nullptr};
  ClipEncoder encoder{nullptr};
  torch::nn::LayerNorm final_layer_norm{nullptr};

 private:
  ClipTextConfig config_;
};
TORCH_MODULE(ClipTextModel);

// A whole CLIP checkpoint. vision/text are null when the config lacks that tower; the
// projections (visual_projection [P, Dv], text_projection [P, Dt], no bias) and logit_scale
// are defined only when the checkpoint holds them (a CLIPModel checkpoint does).
struct ClipEncoders {
  ClipConfig config;
  ClipVisionModel vision{nullptr};
  ClipTextModel text{nullptr};
  torch::nn::Linear visual_projection{nullptr};
  torch::nn::Linear text_projection{nullptr};
  torch::Tensor logit_scale;  // scalar

  // Every parameter under its HF checkpoint key ("vision_model.…", "text_model.…",
  // "visual_projection.weight", "text_projection.weight", "logit_scale").
  std::vector<std::pair<std::string, torch::Tensor>> named_tensors() const;
  // Moves every module and tensor.
  void to(torch::Device device, torch::Dtype dtype);
  void eval();
};

// Random weights (seeded, CPU fp32) in the HF init style (normal std 0.02 for linear and
// embedding weights, LayerNorm 1/0); with_projections adds projections and logit_scale.
ClipEncoders make_random_clip(const ClipConfig& config, std::uint64_t seed, bool with_projections = true);

}  // namespace gp::model
