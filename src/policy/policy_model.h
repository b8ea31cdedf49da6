#pragma once
// The closed-loop benchmark's visuomotor behaviour-cloning policy (docs/policy.md): three
// camera images, the robot state and the instruction -> an action chunk.
//
//   head   uint8 [B,3,S,S] (S = head_size, the resolution the crosshair was drawn at)
//          -> conv k=patch s=patch (C1) -> GELU -> conv 3x3 s2 (D) -> GELU -> conv 3x3 (D) -> GELU
//          -> patch tokens X [B,G*G,D] (G = S / (2 patch): 14 at 224 with patch 8) + learned
//          position embedding
//   text   frozen CLIP text tokens [B,T,Dt] + mask [B,T] (the predictor's text tower) -> Linear D
//   language-to-vision attention: the instruction tokens are the queries over X (heads H):
//          A [B,H,T,G*G] = softmax(q k^T / sqrt(D/H)); out = masked mean over T of Wo(A v) [B,D].
//          attention() = A averaged over heads and the real text tokens [B,G*G] (sums to 1): the
//          map the aux-loss method pulls toward the recorded gaze.
//   spatial X -> 1x1 conv (spatial_channels) -> flatten -> Linear (spatial_out)
//   keypoints (keypoints > 0) the first head conv's map [B,32,S/patch,S/patch] -> conv 3x3
//          (keypoints) -> spatial softmax -> each channel's expected (x, y), both in [-1, 1]
//          over the map's cell centres (x to the right, y down) [B,2 keypoints]
//   wrists uint8 [B,3,h,w] each -> conv k=wrist_patch s=wrist_patch (16) -> GELU -> conv 3x3 s2
//          (32) -> GELU -> flatten -> Linear (wrist_out); separate weights per wrist; with
//          wrist_keypoints > 0 also the first conv's map -> conv 3x3 (wrist_keypoints) -> spatial
//          softmax [B,2 wrist_keypoints]
//   film (film both) the pooled instruction [B,D] -> Linear -> per-channel (gamma, beta) for the
//          first head conv's map (C1) and for X before the tokens (D): map * (1 + gamma) + beta,
//          so the instruction selects what the keypoints and the spatial path see (FiLM, Perez
//          et al. 2018, as RT-1 conditions its image encoder); zero-initialised, so it starts as
//          the unconditioned network. film tokens: X only (Linear D -> 2D); the first map, and so
//          the keypoints, stay the same for every instruction
//   state  normalised [B,14] -> Linear D
//   trunk  concat(l2v, spatial, keypoints, wrists (+ their keypoints), state, pooled text)
//          -> (Linear trunk, GELU) x 2
//          -> Linear horizon * action_dim -> normalised actions [B,horizon,action_dim]
// Images are scaled to [-2, 2) ((x / 255 - 0.5) / 0.25). Normalisation of state and actions
// (mean/std per dimension) and the delta_joints offset are the caller's (policy_train.h,
// policy_run.h).
// Thread-safety: one forward pass at a time per module.

#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace gp::policy {

struct PolicyConfig {
  int head_size = 224;
  int wrist_width = 128;
  int wrist_height = 96;
  int patch = 8;
  int wrist_patch = 8;
  int dim = 64;  // D
  int heads = 4;
  int spatial_channels = 16;
  int spatial_out = 256;
  int wrist_out = 128;
  // Spatial-softmax keypoints (Levine et al. 2016; robomimic's visual readout) of the head and
  // of each wrist view; 0 turns a readout off. A config without these fields (runs written
  // before they existed) reads as 0.
  int keypoints = 32;
  int wrist_keypoints = 16;
  int trunk = 512;
  int horizon = 10;
  int state_dim = 14;
  int action_dim = 14;
  int text_width = 64;  // Dt, set from the text tower
  // Joint actions relative to the current state (openpi's ALOHA delta actions): the chunk's
  // arm-joint targets are action - state of the observed frame, the grippers (6, 13) absolute.
  bool delta_joints = true;
  // Instruction-conditioned head features (FiLM, above): which head maps it modulates. In JSON
  // "film" is true (both), false (none) or "tokens"; a config without the field (runs written
  // before it existed) reads as none.
  enum class Film { none, both, tokens };
  Film film = Film::both;

  int grid() const { return head_size / (2 * patch); }
  nlohmann::json to_json() const;
  // Missing fields keep their defaults; non-positive or inconsistent sizes throw gp::UserError.
  static PolicyConfig from_json(const nlohmann::json& j);
};

// "none", "both", "tokens"; film_from_name throws gp::UserError naming any other value.
const char* film_name(PolicyConfig::Film film);
PolicyConfig::Film film_from_name(const std::string& name);

struct PolicyOutput {
  torch::Tensor actions;    // [B,horizon,action_dim], normalised
  torch::Tensor attention;  // [B,G*G], language-to-vision attention (rows sum to 1)
};

class VisuomotorPolicyImpl : public torch::nn::Module {
 public:
  explicit VisuomotorPolicyImpl(PolicyConfig config);
  // head [B,3,S,S], left/right [B,3,h,w]: uint8 or float already scaled; state [B,14]
  // normalised; text [B,T,Dt] float; text_mask [B,T] bool (>= 1 true per row).
  PolicyOutput forward(const torch::Tensor& head, const torch::Tensor& left, const torch::Tensor& right,
                       const torch::Tensor& state, const torch::Tensor& text, const torch::Tensor& text_mask);
  const PolicyConfig& config() const { return config_; }
  std::int64_t parameter_count() const;

 private:
  PolicyConfig config_;
  torch::nn::Conv2d head1_{nullptr}, head2_{nullptr}, head3_{nullptr}, spatial_{nullptr};
  torch::Tensor pos_;  // [G*G, D]
  torch::nn::Linear text_proj_{nullptr}, q_{nullptr}, k_{nullptr}, v_{nullptr}, o_{nullptr},
      spatial_fc_{nullptr};
  torch::nn::LayerNorm ln_text_{nullptr}, ln_tokens_{nullptr};
  torch::nn::Conv2d wl1_{nullptr}, wl2_{nullptr}, wr1_{nullptr}, wr2_{nullptr};
  torch::nn::Conv2d head_kp_{nullptr}, wl_kp_{nullptr}, wr_kp_{nullptr};  // null when off
  torch::nn::Linear wl_fc_{nullptr}, wr_fc_{nullptr}, state_fc_{nullptr}, fc1_{nullptr}, fc2_{nullptr},
      out_{nullptr}, film_{nullptr};
};
TORCH_MODULE(VisuomotorPolicy);

// [14] float32: 1 on the arm joints when config.delta_joints, 0 on the grippers (and everywhere
// otherwise); chunk targets are action - mask * state.
torch::Tensor delta_mask(const PolicyConfig& config);

// Expected (x, y) of softmax(features) over each channel's H x W map: [B,C,H,W] -> [B,2C] laid out
// (x_0..x_{C-1}, y_0..y_{C-1}); x = -1 at the centre of the leftmost column and +1 at the
// rightmost (y likewise, top to bottom); a 1-wide axis gives 0.
torch::Tensor spatial_softmax(const torch::Tensor& features);

// Mean absolute error over every element (the behaviour-cloning loss on normalised actions).
torch::Tensor chunk_l1_loss(const torch::Tensor& pred, const torch::Tensor& target);
// KL(target || attention) per row, averaged over rows whose target sums to > 0 (rows of all
// zeros, frames without a valid gaze, are left out); 0 when there are none. [B,G*G] each.
torch::Tensor attention_kl_loss(const torch::Tensor& attention, const torch::Tensor& target);

void save_policy_weights(VisuomotorPolicy& model, const std::filesystem::path& path);  // atomic
// gp::UserError naming the file when it is missing, unreadable or does not match the config.
void load_policy_weights(VisuomotorPolicy& model, const std::filesystem::path& path);

}  // namespace gp::policy
