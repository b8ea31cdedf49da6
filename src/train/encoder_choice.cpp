#include "train/encoder_choice.h"

#include "core/error.h"
#include "model/checkpoint.h"

namespace gp::train {

torch::Device default_device() { return torch::cuda::is_available() ? torch::Device(torch::kCUDA) : torch::Device(torch::kCPU); }

nlohmann::json prepare_encoders(const EncoderChoice& choice, const std::filesystem::path& run_dir, torch::Device device,
                                std::unique_ptr<model::FrozenEncoders>& out) {
  if (!choice.clip_dir.empty()) {
    out = std::make_unique<model::FrozenEncoders>(model::FrozenEncoders::load(choice.clip_dir, device));
    return {{"kind", "clip"},
            {"clip_dir", std::filesystem::absolute(choice.clip_dir).string()},
            {"identity", out->identity()}};
  }
  if (choice.encoder != "tiny")
    throw UserError("--encoder must be 'tiny' (or give --clip DIR for real weights), got '" + choice.encoder + "'");
  auto enc = model::FrozenEncoders::make_tiny(kTinyEncoderSeed, torch::kCPU);
  std::filesystem::create_directories(run_dir);
  const auto dir = run_dir / "encoder";
  if (!std::filesystem::exists(dir / "model.safetensors")) {
    const auto tmp = run_dir / "encoder.tmp";
    std::filesystem::remove_all(tmp);
    model::save_clip(tmp, enc.clip());
    std::filesystem::remove_all(dir);
    std::filesystem::rename(tmp, dir);
  }
  // Reload from disk so training uses exactly what eval/serve will load.
  out = std::make_unique<model::FrozenEncoders>(model::FrozenEncoders::load(dir, device));
  if (out->identity() != enc.identity())
    throw UserError(dir.string() + ": saved tiny encoder does not reproduce the seeded one");
  return {{"kind", "tiny"}, {"seed", kTinyEncoderSeed}, {"identity", out->identity()}};
}

}  // namespace gp::train
