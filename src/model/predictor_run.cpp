#include "model/predictor_run.h"

#include <cstring>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/json_file.h"
#include "model/checkpoint.h"
#include "model/device.h"
#include "model/predictor_tokenizer.h"
#include "model/preprocess_torch.h"

namespace gp::model {
namespace {

constexpr std::uint64_t kFnvOffset = 1469598103934665603ull;
constexpr std::uint64_t kFnvPrime = 1099511628211ull;

std::uint64_t fnv1a(std::uint64_t h, const void* data, std::size_t n) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * kFnvPrime;
  return h;
}

std::string hex16(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace

std::string clip_identity(const ClipEncoders& clip) {
  // The architecture fields that change the tokens (not ids/metadata that may not round-trip).
  const auto& v = clip.config.vision;
  const auto& t = clip.config.text;
  std::ostringstream cfg;
  cfg << v.hidden_size << ' ' << v.intermediate_size << ' ' << v.num_hidden_layers << ' '
      << v.num_attention_heads << ' ' << v.image_size << ' ' << v.patch_size << ' ' << v.hidden_act << ' '
      << v.layer_norm_eps << '|' << t.hidden_size << ' ' << t.intermediate_size << ' ' << t.num_hidden_layers
      << ' ' << t.num_attention_heads << ' ' << t.vocab_size << ' ' << t.hidden_act << ' '
      << t.layer_norm_eps;
  const auto cs = cfg.str();
  std::uint64_t h = fnv1a(kFnvOffset, cs.data(), cs.size());
  for (const auto& [name, tensor] : clip.named_tensors()) {
    h = fnv1a(h, name.data(), name.size());
    auto c = tensor.detach().to(torch::kCPU, torch::kFloat32).contiguous();
    h = fnv1a(h, c.data_ptr(), static_cast<std::size_t>(c.numel()) * sizeof(float));
  }
  return hex16(h);
}

std::int64_t clip_parameter_count(const ClipConfig& config) {
  // Closed form of the HF module shapes (checked against built modules in the tests).
  auto layers = [](std::int64_t n, std::int64_t d, std::int64_t i) {
    return n * (4 * (d * d + d) + 4 * d + (d * i + i) + (i * d + d));
  };
  std::int64_t total = 0;
  if (config.has_vision) {
    const auto& v = config.vision;
    const auto d = v.hidden_size;
    total += d * v.num_channels * v.patch_size * v.patch_size + d + v.num_positions() * d + 2 * d +
             layers(v.num_hidden_layers, d, v.intermediate_size) + 2 * d;
  }
  if (config.has_text) {
    const auto& t = config.text;
    const auto d = t.hidden_size;
    total += t.vocab_size * d + t.max_position_embeddings * d +
             layers(t.num_hidden_layers, d, t.intermediate_size) + 2 * d;
  }
  return total;
}

FrozenEncoders::FrozenEncoders(ClipEncoders clip, InstructionTokenizer tokenizer, std::string tokenizer_name,
                               std::string identity, torch::Device device)
    : clip_(std::move(clip)),
      tokenizer_(std::move(tokenizer)),
      tokenizer_name_(std::move(tokenizer_name)),
      identity_(std::move(identity)),
      device_(device) {
  GP_CHECK(clip_.vision && clip_.text, "FrozenEncoders needs both CLIP towers");
  GP_CHECK(clip_.config.vision.num_patches() == 196, "FrozenEncoders expects 196 patches (14x14)");
  clip_.to(device_, torch::kFloat32);
  clip_.eval();
  for (auto& p : clip_.vision->parameters()) p.set_requires_grad(false);
  for (auto& p : clip_.text->parameters()) p.set_requires_grad(false);
}

ClipConfig FrozenEncoders::tiny_config() {
  ClipConfig c;
  c.vision.hidden_size = 128;
  c.vision.intermediate_size = 256;
  c.vision.num_hidden_layers = 2;
  c.vision.num_attention_heads = 4;
  c.vision.image_size = 224;
  c.vision.patch_size = 16;
  c.text.hidden_size = 64;
  c.text.intermediate_size = 128;
  c.text.num_hidden_layers = 2;
  c.text.num_attention_heads = 4;
  c.projection_dim = 64;
  return c;
}

FrozenEncoders FrozenEncoders::make_tiny(std::uint64_t seed, torch::Device device,
                                         const std::filesystem::path& tokenizer_dir) {
  auto clip = make_random_clip(tiny_config(), seed, true);
  {
    torch::NoGradGuard ng;
    auto& pos = clip.vision->embeddings->position_embedding->weight;
    pos.mul_(0.5 / 0.02);
  }
  auto id = clip_identity(clip);
  auto tok = make_instruction_tokenizer(tokenizer_dir);
  return FrozenEncoders(std::move(clip), tok.tokenize, tok.name, id, device);
}

FrozenEncoders FrozenEncoders::make_random_vitb16(std::uint64_t seed, torch::Device device) {
  auto clip = make_random_clip(vit_b16_config(), seed, false);
  auto tok = make_instruction_tokenizer({});
  return FrozenEncoders(std::move(clip), tok.tokenize, tok.name, "random-vitb16-seed" + std::to_string(seed),
                        device);
}

FrozenEncoders FrozenEncoders::load(const std::filesystem::path& clip_dir, torch::Device device) {
  auto snapshot = find_clip_snapshot(clip_dir);
  auto clip = load_clip(snapshot, torch::kCPU, torch::kFloat32);
  if (!clip.vision || !clip.text)
    throw UserError(snapshot.string() +
                    ": the predictor needs a CLIP checkpoint with both vision and text towers");
  if (clip.config.vision.num_patches() != 196)
    throw UserError(snapshot.string() + ": vision tower gives " +
                    std::to_string(clip.config.vision.num_patches()) +
                    " patches; the predictor needs 196 (14x14, e.g. ViT-B/16 at 224)");
  auto id = clip_identity(clip);
  auto tok = make_instruction_tokenizer(snapshot);
  return FrozenEncoders(std::move(clip), tok.tokenize, tok.name, id, device);
}

torch::Tensor gaze_probabilities(const torch::Tensor& logits) {
  return torch::softmax(logits.flatten(1).to(torch::kFloat32), 1).to(torch::kCPU).contiguous();
}

torch::Tensor FrozenEncoders::encode_images(const std::vector<ImageRGB8>& frames) {
  GP_CHECK(!frames.empty(), "encode_images: no frames");
  torch::InferenceMode guard;
  const auto s = clip_.config.vision.image_size;
  std::vector<torch::Tensor> batch;
  batch.reserve(frames.size());
  for (const auto& f : frames) {
    auto t =
        torch::from_blob(const_cast<std::uint8_t*>(f.data.data()), {f.height, f.width, 3}, torch::kUInt8);
    batch.push_back(predictor_pixels(t, s));
  }
  const auto pixels = torch::cat(batch, 0).to(device_);  // [B,3,224,224]
  if (feature_dtype_ != torch::kFloat32)
    return fast_vision(feature_dtype_)->forward(pixels).slice(1, 1).to(torch::kFloat32);  // [B,196,Dv]
  return clip_.vision->forward(pixels).last_hidden_state.slice(1, 1).clone();
}

void FrozenEncoders::set_feature_dtype(torch::Dtype dtype) {
  feature_dtype_ = dtype;
  if (dtype != torch::kFloat32) fast_vision(dtype);
}

std::shared_ptr<const FastClipVision> FrozenEncoders::fast_vision(torch::Dtype dtype) {
  GP_CHECK(dtype != torch::kFloat32, "fast_vision: float32 runs the tower itself");
  if (!fast_vision_ || fast_vision_->dtype() != dtype)
    fast_vision_ = std::make_shared<const FastClipVision>(clip_.vision, dtype, device_);
  return fast_vision_;
}

std::string FrozenEncoders::feature_identity() const {
  if (feature_dtype_ == torch::kFloat32) return identity_;
  std::string id = identity_;
  id += '+';
  id += dtype_name(feature_dtype_);
  return id;
}

TextTokens FrozenEncoders::encode_text(const std::string& instruction) {
  torch::InferenceMode guard;
  auto ids = tokenizer_(instruction);
  GP_CHECK(!ids.empty(), "tokenizer returned no ids");
  auto t = torch::tensor(ids, torch::kInt64).view({1, -1}).to(device_);
  auto out = clip_.text->forward(t);
  TextTokens r;
  r.tokens = out.last_hidden_state.clone();  // [1,T,Dt]
  r.mask = torch::ones({1, t.size(1)}, torch::TensorOptions().dtype(torch::kBool).device(device_));
  return r;
}

FrozenEncoders load_recorded_encoders(const std::filesystem::path& run_dir, const nlohmann::json& enc,
                                      const std::string& source, torch::Device device) {
  if (!enc.is_object()) throw UserError(source + ": field 'encoder' must be an object");
  const std::string kind = enc.value("kind", "");
  const std::string want_id = enc.value("identity", "");
  std::filesystem::path enc_dir;
  if (kind == "tiny") {
    enc_dir = run_dir / "encoder";
  } else if (kind == "clip") {
    enc_dir = enc.value("clip_dir", "");
  } else {
    throw UserError(source + ": field 'encoder.kind' must be \"tiny\" or \"clip\", got " +
                    enc.value("kind", nlohmann::json()).dump());
  }
  auto encoders = FrozenEncoders::load(enc_dir, device);
  if (!want_id.empty() && encoders.identity() != want_id)
    throw UserError(enc_dir.string() +
                    ": encoder weights differ from the ones the run was trained with (identity " +
                    encoders.identity() + ", " + source + " says " + want_id + ")");
  const auto feature_dtype = enc.find("feature_dtype");
  if (feature_dtype != enc.end()) {
    if (!feature_dtype->is_string())
      throw UserError(source + ": field 'encoder.feature_dtype' must be \"fp32\" or \"bf16\", got " +
                      feature_dtype->dump());
    encoders.set_feature_dtype(
        parse_dtype(feature_dtype->get<std::string>(), source + " encoder.feature_dtype"));
  }
  return encoders;
}

PredictorRun load_predictor_run(const std::filesystem::path& run_dir, torch::Device device) {
  const auto run_json = run_dir / "run.json";
  if (!std::filesystem::is_regular_file(run_json))
    throw UserError(run_json.string() + ": cannot open (is " + run_dir.string() + " a predictor run?)");
  nlohmann::json run = read_json_file(run_json);
  if (!run.contains("encoder") || !run["encoder"].is_object() || !run.contains("predictor"))
    throw UserError(run_json.string() + ": missing 'encoder' or 'predictor'");
  auto encoders = load_recorded_encoders(run_dir, run["encoder"], run_json.string(), device);
  auto cfg = PredictorConfig::from_json(run["predictor"]);
  GazePredictor head(cfg);
  load_predictor_weights(head, run_dir / "model.pt");
  head->to(device);
  head->eval();
  const double sigma = run.value("sigma", 16.0);
  return PredictorRun{run_dir, run, cfg, std::move(encoders), head, sigma};
}

}  // namespace gp::model
