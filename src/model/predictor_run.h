#pragma once
// Frozen CLIP encoders as the predictor sees them, and a trained predictor run bundled for use.
//
// A run directory (written by `gazeprompt train`, read by eval / serve / the runtime):
//   run.json          {"encoder": {"kind": "clip"|"tiny", "clip_dir": "...", "identity": "..."},
//                      "predictor": PredictorConfig JSON, "sigma", "seed", "split": {...}, ...}
//   model.pt          best (lowest validation loss) head weights (save_predictor_weights)
//   encoder/          only for kind "tiny": config.json + model.safetensors of the random
//                     tiny CLIP (HF layout, model/checkpoint.h), so every later user gets the
//                     same encoder bit for bit
//   metrics.jsonl, checkpoint/, eval.json, ...: see docs/predictor.md
//
// Typical use by the streaming runtime:
//   auto run = gp::model::load_predictor_run(dir, torch::kCUDA);
//   auto text = run.encoders.encode_text(instruction);            // once per instruction
//   auto tokens = run.encoders.encode_images({frame});             // [1,196,Dv], per frame
//   auto cond = run.head->condition_frame(tokens, text.tokens, text.mask);  // [1,196,256], cache it
//   auto logits = run.head->fuse_and_decode(torch::stack({c0, c1, c2}, 1)); // [1,224,224]
//
// Image preprocessing (encode_images): the whole stored frame is resized to 224x224 (bilinear,
// antialiased; no crop, so gaze maps by a plain scale of each axis, as the project's
// coordinate convention requires), scaled to [0,1] and normalised with CLIP's mean/std.
// Thread-safety: FrozenEncoders and PredictorRun are used from one thread at a time.

#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/image.h"
#include "model/clip.h"
#include "model/clip_fast.h"
#include "model/predictor.h"

namespace gp::model {

struct TextTokens {
  torch::Tensor tokens;  // [1,T,Dt] float32, text last_hidden_state
  torch::Tensor mask;    // [1,T] bool, true for real tokens
};

// Token ids of an instruction with BOS/EOS, as the CLIP text tower expects ([T] int64).
using InstructionTokenizer = std::function<std::vector<std::int64_t>(const std::string&)>;

class FrozenEncoders {
 public:
  FrozenEncoders(ClipEncoders clip, InstructionTokenizer tokenizer, std::string tokenizer_name,
                 std::string identity, torch::Device device);

  // A CLIP snapshot directory (config.json + weights, see model/checkpoint.h); the tokenizer
  // is read from the same directory (see model/predictor_tokenizer.h).
  static FrozenEncoders load(const std::filesystem::path& clip_dir, torch::Device device);
  // The "tiny" encoder: random weights from a fixed seed (vision width 128, 2 layers, patch
  // 16 at 224, so 196 tokens; text width 64, 2 layers, CLIP vocabulary); tokenizer from
  // `tokenizer_dir` (empty: the word-level stand-in). Its patch position embeddings are drawn
  // at the scale of the patch embeddings (std 0.5 instead of CLIP's 0.02 init), so that, like
  // a trained CLIP's, its tokens say where they are; at 0.02 a random tower's tokens carry
  // almost no position and the permutation-equivariant predictor head could not tell
  // identical objects apart by place.
  static FrozenEncoders make_tiny(std::uint64_t seed, torch::Device device,
                                  const std::filesystem::path& tokenizer_dir = {});
  static ClipConfig tiny_config();
  // Random-weight towers of the ViT-B/16 shape (benchmarks; no download), word-level stand-in
  // tokenizer, no projections. Identity "random-vitb16-seed<seed>" (the weights are a pure
  // function of the seed, so no hash over the ~150M weights is taken).
  static FrozenEncoders make_random_vitb16(std::uint64_t seed, torch::Device device);

  // frames at any stored size -> [B,196,Dv] float32 on the encoder device (CLS dropped),
  // computed in feature_dtype().
  torch::Tensor encode_images(const std::vector<ImageRGB8>& frames);
  // The precision encode_images computes in: float32 (the default) or bf16 through a
  // FastClipVision copy of the vision tower (model/clip_fast.h), made here on first use.
  // Train, eval and `features` set model::inference_dtype (bf16 where fast, `--fp32` off).
  void set_feature_dtype(torch::Dtype dtype);
  torch::Dtype feature_dtype() const { return feature_dtype_; }
  // The FastClipVision copy of the vision tower in `dtype` (not float32), made on first use and
  // shared by encode_images and the run's reduced-precision copies (model/reduced_precision.h),
  // so a process holds one ~172 MB bf16 copy of ViT-B/16, not two. Not thread-safe: callers
  // serialise (the streaming runtime's model mutex; training is single-threaded).
  std::shared_ptr<const FastClipVision> fast_vision(torch::Dtype dtype);
  // identity() plus the feature precision ("+bf16"); keys the feature cache, since bf16
  // features differ from float32 ones in their low bits.
  std::string feature_identity() const;
  TextTokens encode_text(const std::string& instruction);

  const ClipEncoders& clip() const { return clip_; }
  std::int64_t vision_width() const { return clip_.config.vision.hidden_size; }
  std::int64_t text_width() const { return clip_.config.text.hidden_size; }
  // Content hash of config + weights (hex); keys the feature cache.
  const std::string& identity() const { return identity_; }
  const std::string& tokenizer_name() const { return tokenizer_name_; }
  torch::Device device() const { return device_; }

 private:
  ClipEncoders clip_;
  InstructionTokenizer tokenizer_;
  std::string tokenizer_name_;
  std::string identity_;
  torch::Device device_;
  torch::Dtype feature_dtype_ = torch::kFloat32;
  std::shared_ptr<const FastClipVision> fast_vision_;  // the last fast_vision() made, any dtype
};

// FNV-1a 64-bit over the architecture fields of the config + every named tensor (fp32 bytes), 16 hex digits.
std::string clip_identity(const ClipEncoders& clip);

// Frozen-parameter count of a CLIP configuration (both towers, no projections); closed form,
// nothing is allocated.
std::int64_t clip_parameter_count(const ClipConfig& config);

struct ReducedPrecision;

struct PredictorRun {
  std::filesystem::path dir;
  nlohmann::json run;  // run.json as read
  PredictorConfig config;
  FrozenEncoders encoders;
  GazePredictor head{nullptr};  // eval mode, on the device, float32
  double sigma = 16.0;
  // bf16 inference copies, made on first use (model/reduced_precision.h).
  std::shared_ptr<ReducedPrecision> reduced{};
};

// The predictor's logits [B, G, G] (any dtype, any device) as probabilities: softmax over the
// G*G cells, float32 [B, G*G], contiguous on the CPU (the readout, core/heatmap.h read_gaze).
torch::Tensor gaze_probabilities(const torch::Tensor& logits);

// The frozen encoders of a run directory from its "encoder" record (prepare_encoders in
// train/encoder_choice.h writes it): kind "tiny" loads RUN/encoder, kind "clip" its clip_dir; a
// recorded identity must match. `source` (the JSON file) is named in errors.
FrozenEncoders load_recorded_encoders(const std::filesystem::path& run_dir, const nlohmann::json& record,
                                      const std::string& source, torch::Device device);

// Reads run.json, rebuilds the encoders (tiny: from RUN/encoder; clip: run.json's clip_dir,
// whose identity must match), loads model.pt. UserError naming the file on any mismatch.
PredictorRun load_predictor_run(const std::filesystem::path& run_dir, torch::Device device);

}  // namespace gp::model
