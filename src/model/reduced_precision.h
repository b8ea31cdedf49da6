#pragma once
// Reduced-precision inference copies of a predictor run: the vision tower as a FastClipVision
// (model/clip_fast.h, shared with the run's feature extraction) and a copy of the head, both in
// `dtype` on the run's device. The run's
// own modules stay float32 and untouched, so training, evaluation and any number of streams can
// share one run whatever precision each of them uses.
//
// The text tower is not copied: the instruction is encoded once per change in float32 and its
// tokens are cast to `dtype`.
//
// Thread-safety: reduced_precision() must be called under the run's model mutex (the streaming
// runtime's); the returned copies are then used under the same mutex.

#include <torch/torch.h>

#include <memory>
#include <vector>

#include "model/clip_fast.h"
#include "model/packed_linear.h"
#include "model/predictor.h"
#include "model/predictor_run.h"

namespace gp::model {

// The head's decoder (GazePredictor::decode) on PackedLinear: each ConvTranspose2d(k2, s2) + GELU
// stage is one matrix product over the stage's pixels, with the bias, the GELU and the 2x2 pixel
// shuffle in its epilogue, channels-last bf16 from stage to stage; the last 3x3 convolution (the
// logits) stays float32, as in copy_head. Where supported(): PackedLinear::supported() and every
// stage width a multiple of 16.
class FastDecoder {
 public:
  static bool supported(const PredictorConfig& config);
  explicit FastDecoder(const GazePredictor& head);  // copies the weights; any dtype
  // tokens [B,196,D] bf16 (GazePredictor::fuse) -> logits [B,224,224] float32.
  torch::Tensor forward(const torch::Tensor& tokens) const;

 private:
  int grid_ = 14;
  std::vector<PackedLinear> stages_;
  torch::Tensor conv_w_, conv_b_;  // float32 [1,C,3,3], [1]
};

// The head's temporal fusion (GazePredictor::fuse) on PackedLinear, same layer structure: q/k/v
// fused into one product where queries and keys are the same tokens, the FFN's exact GELU in
// fc1's epilogue, the attention and FFN outputs added into the residual stream by the products'
// epilogues. Where supported(): PackedLinear::supported() and even widths.
class FastFusion {
 public:
  static bool supported(const PredictorConfig& config);
  explicit FastFusion(const GazePredictor& head);  // copies the weights; any dtype
  // frames [B,N,196,D] bf16 (condition_frame outputs, oldest first) -> [B,196,D] bf16.
  torch::Tensor forward(const torch::Tensor& frames) const;

 private:
  struct Layer {
    torch::Tensor ln_attn_w, ln_attn_b, ln_ffn_w, ln_ffn_b;
    PackedLinear qkv, q, kv, out, fc1, fc2;  // qkv for all layers but the last; q and kv for the last
  };
  PredictorConfig config_;
  torch::Tensor temporal_, final_ln_w_, final_ln_b_;
  std::vector<Layer> layers_;
};

struct ReducedPrecision {
  torch::Dtype dtype;
  std::shared_ptr<const FastClipVision> vision;  // the encoders' copy (FrozenEncoders::fast_vision)
  GazePredictor head;                            // eval mode, same weights as the run's head, in dtype
  std::shared_ptr<const FastDecoder> decoder{};  // head's decoder on PackedLinear; null where unsupported
  std::shared_ptr<const FastFusion> fusion{};    // head's fusion on PackedLinear; null where unsupported
};

// The run's copies in `dtype`, made on the first call and kept in the run (later calls with the
// same dtype return them; another dtype replaces them).
std::shared_ptr<ReducedPrecision> reduced_precision(PredictorRun& run, torch::Dtype dtype);

// A copy of `head` (same config and weights) in `dtype` on `device`, eval mode; its final 3x3
// convolution (the only Conv2d: it makes the logits) stays float32, so the logits are float32.
GazePredictor copy_head(const GazePredictor& head, torch::Dtype dtype, torch::Device device);

}  // namespace gp::model
