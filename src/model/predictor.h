#pragma once
// The gaze predictor head (paper sec:method:predictor, tab:impl): everything trainable that sits
// on top of the frozen CLIP vision and text towers.
//
//   vision tokens [B,N,196,Dv] (frozen CLIP, last_hidden_state without CLS)
//   text tokens   [B,T,Dt] + mask [B,T] (frozen CLIP text last_hidden_state)
//     -> linear projections of both to D=256
//     -> per-frame prompt conditioning: vision queries attend to text keys/values (H=4 heads,
//        key padding mask from text_mask), then an FFN. Pre-LN residual blocks:
//          x = x + CrossAttn(LN_q(x), LN_kv(t));  x = x + FFN(LN_f(x))
//     -> + learnable temporal position embedding per frame slot (frame n of N gets emb[n]).
//        Spatial position needs no new embedding: CLIP adds its own learned position
//        embedding to every patch before its transformer and the residual stream carries it.
//     -> temporal fusion: L=2 pre-LN transformer encoder layers (H=4, GELU FFN) over all N*196
//        tokens, final LayerNorm
//     -> the last frame's 196 tokens, reshaped to a [D,14,14] map (only they are read out, so
//        the last fusion layer computes its queries and FFN for them alone: the same values)
//     -> upsampler: ConvTranspose2d(k=2,s=2) + GELU per stage (14->28->56->112->224), then a
//        3x3 conv to one channel
//     -> logits [B,224,224] (softmax over all 224*224 cells gives the gaze heatmap)
//
// Frame order: frames[:, N-1] is the current (latest) frame; frames[:, 0] the oldest.
// text_mask: bool (or 0/1) [B,T], true where the token is real; false tokens are ignored as keys.
// Every row must have at least one true entry (CLIP text always has BOS/EOS).
//
// With the ViT-B/16 widths (Dv=768, Dt=512) and the defaults below the head has 2,873,729
// trainable parameters (the paper: ~2.9M); tests/model/test_predictor.cpp checks it.
//
// Thread-safety: a module may run forward passes from one thread at a time.

#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <vector>

namespace gp::model {

struct PredictorConfig {
  int vision_width = 768;  // Dv: CLIP vision hidden size
  int text_width = 512;    // Dt: CLIP text hidden size
  int grid = 14;           // vision tokens per side (196 = 14*14)
  int num_frames = 3;      // N
  int fusion_dim = 256;    // D
  int cond_heads = 4;
  int cond_ffn = 1024;
  int fusion_layers = 2;
  int fusion_heads = 4;
  int fusion_ffn = 1024;
  std::vector<int> upsampler_channels = {128, 64, 32, 16};  // one k2/s2 stage each
  double dropout = 0.0;

  int output_size() const { return grid << upsampler_channels.size(); }  // 224 with the defaults
  int tokens_per_frame() const { return grid * grid; }

  nlohmann::json to_json() const;
  // Missing fields keep their defaults; wrong types or non-positive sizes throw gp::UserError.
  static PredictorConfig from_json(const nlohmann::json& j);
};

class GazePredictorImpl : public torch::nn::Module {
 public:
  explicit GazePredictorImpl(PredictorConfig config);

  // Projection + prompt conditioning of one frame per batch row.
  // vision_tokens [B,196,Dv] or [B,197,Dv] (a leading CLS token is dropped),
  // text_tokens [B,T,Dt], text_mask [B,T] -> [B,196,D].
  torch::Tensor condition_frame(const torch::Tensor& vision_tokens, const torch::Tensor& text_tokens,
                                const torch::Tensor& text_mask);

  // Temporal fusion + readout. frames [B,N,196,D] (output of condition_frame, oldest first)
  // -> logits [B,224,224].
  torch::Tensor fuse_and_decode(const torch::Tensor& frames);
  // Its two halves: fuse(frames) -> the newest frame's tokens after the final LayerNorm
  // [B,196,D] (row p = patch (p / 14, p % 14)); decode(tokens) -> logits [B,224,224].
  torch::Tensor fuse(const torch::Tensor& frames);
  torch::Tensor decode(const torch::Tensor& tokens);
  // ConvTranspose2d(k2, s2) + GELU per stage, then the 3x3 Conv2d to one channel.
  const torch::nn::Sequential& upsampler() const { return upsampler_; }

  // vision_tokens [B,N,196|197,Dv], text_tokens [B,T,Dt], text_mask [B,T] -> logits [B,224,224].
  torch::Tensor forward(const torch::Tensor& vision_tokens, const torch::Tensor& text_tokens,
                        const torch::Tensor& text_mask);

  const PredictorConfig& config() const { return config_; }
  std::int64_t parameter_count() const;  // trainable parameters

 private:
  struct Attention {
    torch::nn::Linear q{nullptr}, k{nullptr}, v{nullptr}, out{nullptr};
  };
  Attention make_attention(const std::string& prefix, int dim);
  torch::Tensor attend(Attention& a, int heads, const torch::Tensor& x, const torch::Tensor& kv,
                       const torch::Tensor& key_mask);
  torch::nn::Sequential make_ffn(const std::string& name, int dim, int hidden);

  PredictorConfig config_;
  torch::nn::Linear vision_proj_{nullptr}, text_proj_{nullptr};
  Attention cross_;
  torch::nn::LayerNorm cross_ln_q_{nullptr}, cross_ln_kv_{nullptr}, cross_ln_ffn_{nullptr};
  torch::nn::Sequential cross_ffn_{nullptr};
  torch::Tensor temporal_emb_;  // [N, D]
  std::vector<Attention> self_;
  std::vector<torch::nn::LayerNorm> self_ln_attn_, self_ln_ffn_;
  std::vector<torch::nn::Sequential> self_ffn_;
  torch::nn::LayerNorm final_ln_{nullptr};
  torch::nn::Sequential upsampler_{nullptr};
};
TORCH_MODULE(GazePredictor);

// Trainable parameter count of a configuration (builds the module on the CPU; no weights read).
std::int64_t predictor_parameter_count(const PredictorConfig& config);

// Head weights as a flat name -> tensor archive (torch::serialize format), written atomically.
void save_predictor_weights(GazePredictor& model, const std::filesystem::path& path);
// Throws gp::UserError naming the file when it is missing, unreadable or does not match.
void load_predictor_weights(GazePredictor& model, const std::filesystem::path& path);

}  // namespace gp::model
