#pragma once
// The frozen encoder a training run uses, chosen on the command line, and its run.json record.
//   --clip DIR      real CLIP weights (HF snapshot / cache dir); run.json {"kind":"clip","clip_dir":abs}
//   --encoder tiny  random tiny CLIP from a fixed seed; saved to RUN/encoder/ (config.json +
//                   model.safetensors) so eval and serve rebuild exactly the same encoder.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "model/predictor_run.h"

namespace gp::train {

inline constexpr std::uint64_t kTinyEncoderSeed = 20240611;

struct EncoderChoice {
  std::string clip_dir;
  std::string encoder = "tiny";  // used when clip_dir is empty
  bool bf16 = false;             // `--bf16-features`: bf16 frozen features where bf16 is fast
};

// Builds the encoders and writes RUN/encoder for tiny. Returns the run.json "encoder" record,
// which includes "feature_dtype" ("bf16" or "fp32": model::inference_dtype on `device` unless
// choice.bf16, else "fp32"), the precision the frozen features are computed in; the encoders are set to it,
// and load_recorded_encoders sets it again for eval and serve.
nlohmann::json prepare_encoders(const EncoderChoice& choice, const std::filesystem::path& run_dir,
                                torch::Device device, std::unique_ptr<model::FrozenEncoders>& out);

// The CLIP BPE file packaged with open_clip in the build's Python environment (or
// $GAZEPROMPT_CLIP_BPE); empty when neither exists.
std::filesystem::path packaged_bpe_file();

}  // namespace gp::train
