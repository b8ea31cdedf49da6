#include "train/encoder_choice.h"

#include <cstdlib>

#include "core/error.h"
#include "core/files.h"
#include "model/checkpoint.h"
#include "model/device.h"

namespace gp::train {

std::filesystem::path packaged_bpe_file() {
  if (const char* env = std::getenv("GAZEPROMPT_CLIP_BPE"); env && *env) return env;
#ifdef GP_OPEN_CLIP_BPE
  if (std::filesystem::is_regular_file(GP_OPEN_CLIP_BPE)) return GP_OPEN_CLIP_BPE;
#endif
  return {};
}

nlohmann::json prepare_encoders(const EncoderChoice& choice, const std::filesystem::path& run_dir,
                                torch::Device device, std::unique_ptr<model::FrozenEncoders>& out) {
  if (!choice.clip_dir.empty()) {
    out = std::make_unique<model::FrozenEncoders>(model::FrozenEncoders::load(choice.clip_dir, device));
    out->set_feature_dtype(model::inference_dtype(device, choice.bf16));
    return {{"kind", "clip"},
            {"clip_dir", std::filesystem::absolute(choice.clip_dir).string()},
            {"identity", out->identity()},
            {"feature_dtype", model::dtype_name(out->feature_dtype())}};
  }
  if (choice.encoder != "tiny")
    throw UserError("--encoder must be 'tiny' (or give --clip DIR for real weights), got '" + choice.encoder +
                    "'");
  auto enc = model::FrozenEncoders::make_tiny(kTinyEncoderSeed, torch::kCPU);
  std::filesystem::create_directories(run_dir);
  const auto dir = run_dir / "encoder";
  if (!std::filesystem::exists(dir / "model.safetensors")) {
    remove_stale_temps(dir);
    std::filesystem::remove_all(dir);
    write_atomic(dir, [&](const std::filesystem::path& tmp) {
      model::save_clip(tmp, enc.clip());
      // The tokenizer travels with the run so eval/serve rebuild the same ids.
      if (const auto bpe = packaged_bpe_file(); !bpe.empty())
        std::filesystem::copy_file(bpe, tmp / "bpe_simple_vocab_16e6.txt.gz");
    });
  }
  // Reload from disk so training uses exactly what eval/serve will load.
  out = std::make_unique<model::FrozenEncoders>(model::FrozenEncoders::load(dir, device));
  if (out->identity() != enc.identity())
    throw UserError(dir.string() + ": saved tiny encoder does not reproduce the seeded one");
  out->set_feature_dtype(model::inference_dtype(device, choice.bf16));
  return {{"kind", "tiny"},
          {"seed", kTinyEncoderSeed},
          {"identity", out->identity()},
          {"feature_dtype", model::dtype_name(out->feature_dtype())}};
}

}  // namespace gp::train
