#pragma once
// An inference-only copy of a CLIP vision tower arranged for speed in reduced precision
// (bf16 on CPUs with AMX or AVX512-BF16; any dtype and device works).
//
// Same function as ClipVisionModel::forward(pixels).last_hidden_state (model/clip.h): pixels
// [B, C, S, S] (any floating dtype, normalised as CLIP expects) -> [B, 1+P, D] in `dtype()`, the
// raw encoder output (not post-normed). It differs only in how the work is laid out:
//   - the patch embedding is one matrix product over the unfolded patches;
//   - q, k and v are one fused [3D, D] projection per layer (one GEMM instead of three);
//   - for quick_gelu (x * sigmoid(1.702 x)) the factor 1.702 is folded into fc1's weight and
//     bias, so the activation is one in-place SiLU, and fc2's weight is divided by it (exact in
//     real arithmetic; in bf16 the scaled weights round differently, covered by the accuracy
//     tests: logits cosine >= 0.999 against fp32 at the ViT-B/16 shape);
//   - residual additions and activations are in place;
//   - on a CPU with AMX-BF16 in bf16 (PackedLinear::supported(), model/packed_linear.h) every
//     matrix product runs on weights packed once for the AMX tiles, with the bias, the SiLU and
//     the residual addition in the product's epilogue (fused_kernels() is then true).
// The weights are copied at construction (the source module can change or go away after);
// in bf16 the copy of ViT-B/16 takes about 172 MB.
//
// Thread-safety: forward() keeps no state and may run from several threads at once.

#include <torch/torch.h>

#include <string>
#include <vector>

#include "model/clip.h"
#include "model/packed_linear.h"

namespace gp::model {

class FastClipVision {
 public:
  // allow_packed = false keeps at::linear even where PackedLinear runs (benchmarks, tests).
  FastClipVision(const ClipVisionModel& source, torch::Dtype dtype, torch::Device device,
                 bool allow_packed = true);

  torch::Tensor forward(const torch::Tensor& pixel_values) const;  // [B,C,S,S] -> [B,1+P,D]

  const ClipVisionConfig& config() const { return config_; }
  torch::Dtype dtype() const { return dtype_; }
  torch::Device device() const { return device_; }
  bool fused_kernels() const { return packed_; }  // the PackedLinear path is in use

 private:
  struct Layer {
    torch::Tensor ln1_w, ln1_b, qkv_w, qkv_b, out_w, out_b, ln2_w, ln2_b, fc1_w, fc1_b, fc2_w, fc2_b;
    PackedLinear qkv, out, fc1, fc2;  // set instead of the *_w/*_b matrices when packed_
  };
  void forward_packed_layer(const Layer& l, torch::Tensor& h) const;  // h [B,T,D] updated in place

  ClipVisionConfig config_;
  torch::Dtype dtype_;
  torch::Device device_;
  bool folded_quick_gelu_ = false;
  bool packed_ = false;
  torch::Tensor patch_w_;  // [C*p*p, D]; undefined when packed_
  PackedLinear patch_;
  torch::Tensor class_emb_, pos_emb_, pre_ln_w_, pre_ln_b_;
  std::vector<Layer> layers_;
};

}  // namespace gp::model
