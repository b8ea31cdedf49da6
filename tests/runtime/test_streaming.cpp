// The streaming predictor against the offline window forward on a tiny random-weight run:
// same probabilities and readout for every frame of an episode, instruction encoded once,
// reset semantics, and the cue factory.
#include <gtest/gtest.h>

#include <random>

#include "core/error.h"
#include "core/heatmap.h"
#include "model/device.h"
#include "model/preprocess_torch.h"
#include "model/reduced_precision.h"
#include "runtime/cue_factory.h"
#include "runtime/gaze_cue.h"
#include "runtime/streaming_predictor.h"

namespace gp::runtime {
namespace {

std::shared_ptr<model::PredictorRun> tiny_run() {
  torch::manual_seed(3);
  auto encoders = model::FrozenEncoders::make_tiny(5, torch::kCPU);
  model::PredictorConfig config;
  config.vision_width = static_cast<int>(encoders.vision_width());
  config.text_width = static_cast<int>(encoders.text_width());
  model::GazePredictor head(config);
  head->eval();
  return std::make_shared<model::PredictorRun>(
      model::PredictorRun{"", nlohmann::json::object(), config, std::move(encoders), head, 16.0});
}

std::vector<ImageRGB8> frames(int n, int w, int h) {
  std::mt19937 rng(11);
  std::vector<ImageRGB8> out;
  for (int i = 0; i < n; ++i) {
    ImageRGB8 f(w, h);
    for (auto& p : f.data) p = static_cast<std::uint8_t>(rng());
    out.push_back(std::move(f));
  }
  return out;
}

StreamingOptions fp32() {
  StreamingOptions o;
  o.bf16 = false;
  return o;
}

TEST(StreamingPredictor, MatchesTheOfflineWindowForwardEveryFrame) {
  auto run = tiny_run();
  StreamingPredictor stream(run, fp32());
  EXPECT_EQ(stream.dtype(), torch::kFloat32);
  EXPECT_EQ(stream.kernels(), "cpu fp32");
  const std::string instruction = "pick up the red cup";
  stream.set_instruction(instruction);
  const auto episode = frames(6, 96, 64);  // not 224: exercises the resize
  torch::InferenceMode guard;
  const auto text = run->encoders.encode_text(instruction);
  std::vector<torch::Tensor> tokens;
  Vec2 smoothed{};
  for (std::size_t k = 0; k < episode.size(); ++k) {
    const GazeStep step = stream.step(episode[k].view());
    EXPECT_EQ(step.step_index, static_cast<std::int64_t>(k));
    tokens.push_back(run->encoders.encode_images({episode[k]}));  // [1,196,Dv]
    std::vector<torch::Tensor> window;
    for (int j = static_cast<int>(k) - 2; j <= static_cast<int>(k); ++j)
      window.push_back(tokens[std::max(j, 0)]);
    const auto logits = run->head->forward(torch::stack(window, 1), text.tokens, text.mask);  // [1,224,224]
    const auto probs = torch::softmax(logits.flatten(1), 1).contiguous();
    std::vector<float> ref(probs.data_ptr<float>(), probs.data_ptr<float>() + probs.numel());
    const auto& got = stream.last_probabilities();
    ASSERT_EQ(got.size(), ref.size());
    double max_diff = 0.0;
    for (std::size_t i = 0; i < ref.size(); ++i)
      max_diff = std::max(max_diff, std::abs(double(got[i]) - ref[i]));
    EXPECT_LT(max_diff, 1e-6) << "frame " << k;
    const Vec2 g = soft_argmax_3x3(ref);
    EXPECT_NEAR(step.raw.x, g.x * 96 / 224, 1e-3);
    EXPECT_NEAR(step.raw.y, g.y * 64 / 224, 1e-3);
    smoothed =
        k == 0 ? step.raw : Vec2{0.2 * step.raw.x + 0.8 * smoothed.x, 0.2 * step.raw.y + 0.8 * smoothed.y};
    EXPECT_NEAR(step.gaze.x, smoothed.x, 1e-9);
    EXPECT_NEAR(step.gaze.y, smoothed.y, 1e-9);
    // Confidence: the 3x3 peak mass relative to a perfect prediction of the run's target.
    EXPECT_NEAR(step.peak_mass, peak_mass_3x3(ref), 1e-5);
    EXPECT_NEAR(step.confidence, std::min(1.0, peak_mass_3x3(ref) / target_peak_mass_3x3(run->sigma)), 1e-3);
    EXPECT_GT(step.confidence, 0.0);
    EXPECT_LE(step.confidence, 1.0);
  }
  EXPECT_EQ(stream.text_encodings(), 1);
}

TEST(StreamingPredictor, InstructionIsEncodedOnlyWhenItChanges) {
  auto run = tiny_run();
  StreamingPredictor stream(run);
  const auto f = frames(1, 224, 224);
  stream.set_instruction("a");
  stream.step(f[0].view());
  stream.set_instruction("a");
  stream.step(f[0].view());
  EXPECT_EQ(stream.text_encodings(), 1);
  const auto before = stream.last_probabilities();
  stream.set_instruction("open the drawer");
  stream.reset();
  stream.step(f[0].view());
  EXPECT_EQ(stream.text_encodings(), 2);
  EXPECT_NE(before, stream.last_probabilities());  // the instruction conditions the map
}

TEST(StreamingPredictor, ResetStartsAFreshEpisode) {
  auto run = tiny_run();
  const auto f = frames(4, 224, 224);
  StreamingPredictor a(run);
  for (const auto& frame : f) a.step(frame.view());
  a.reset();
  const GazeStep after = a.step(f[2].view());
  StreamingPredictor b(run);
  const GazeStep fresh = b.step(f[2].view());
  EXPECT_EQ(after.step_index, 0);
  EXPECT_EQ(a.last_probabilities(), b.last_probabilities());
  EXPECT_DOUBLE_EQ(after.gaze.x, fresh.gaze.x);
  EXPECT_DOUBLE_EQ(after.gaze.y, fresh.gaze.y);
}

TEST(StreamingPredictor, SmoothsWithTheRunsReadoutAlphaUnlessTold) {
  auto run = tiny_run();
  const auto f = frames(5, 224, 224);
  EXPECT_DOUBLE_EQ(StreamingPredictor(run, fp32()).ema_alpha(), 0.2);  // no "readout": the default
  run->run["readout"] = {{"ema_alpha", 0.6}};
  StreamingPredictor chosen(run, fp32());
  auto told_options = fp32();
  told_options.ema_alpha = 1.0;
  StreamingPredictor told(run, told_options);
  EXPECT_DOUBLE_EQ(chosen.ema_alpha(), 0.6);
  EXPECT_DOUBLE_EQ(told.ema_alpha(), 1.0);
  Vec2 smoothed{};
  for (std::size_t k = 0; k < f.size(); ++k) {
    const GazeStep a = chosen.step(f[k].view()), b = told.step(f[k].view());
    smoothed = k == 0 ? a.raw : Vec2{0.6 * a.raw.x + 0.4 * smoothed.x, 0.6 * a.raw.y + 0.4 * smoothed.y};
    EXPECT_NEAR(a.gaze.x, smoothed.x, 1e-9);
    EXPECT_NEAR(a.gaze.y, smoothed.y, 1e-9);
    EXPECT_DOUBLE_EQ(b.gaze.x, b.raw.x);  // alpha 1: no smoothing
    EXPECT_DOUBLE_EQ(b.gaze.y, b.raw.y);
  }
}

TEST(GazeCue, ReportsConfidenceAndSuppressesBelowThreshold) {
  auto run = tiny_run();
  const auto f = frames(1, 224, 224);
  GazeCue cue(run);
  EXPECT_EQ(cue.name(), "gaze");
  const Cue c = cue.next(f[0].view(), 0.0);
  ASSERT_TRUE(c.point && c.confidence);
  EXPECT_DOUBLE_EQ(*c.confidence, cue.last_step().confidence);
  EXPECT_GT(*c.confidence, 0.0);
  EXPECT_LT(*c.confidence, 1.0);  // an untrained head is flatter than its sigma-16 targets
  // --min-confidence compares on the same scale: just above suppresses, just below draws.
  GazeCueOptions strict;
  strict.min_confidence = *c.confidence * 1.01;
  GazeCue picky(run, strict);
  const Cue none = picky.next(f[0].view(), 0.0);
  EXPECT_FALSE(none.point.has_value());
  ASSERT_TRUE(none.confidence.has_value());
  EXPECT_DOUBLE_EQ(*none.confidence, *c.confidence);
  GazeCueOptions lenient;
  lenient.min_confidence = *c.confidence * 0.99;
  GazeCue easy(run, lenient);
  EXPECT_TRUE(easy.next(f[0].view(), 0.0).point.has_value());
}

TEST(CueFactory, BuildsEveryCueBehindOneInterface) {
  auto run = tiny_run();
  for (const char* name : {"gaze", "kalman-future", "current", "random", "none"}) {
    auto cue = make_cue(name, {}, run);
    EXPECT_EQ(cue->name(), name);
  }
  EXPECT_THROW(make_cue("gaze", {}, nullptr), UserError);
  EXPECT_THROW(make_cue("sparkles", {}, run), UserError);
  EXPECT_THROW(make_cue_factory("gaze", {}, "", "cpu"), UserError);
  EXPECT_THROW(gp::model::parse_device("tpu"), UserError);
  auto factory = make_cue_factory("random", {}, "", "cpu", /*background=*/true);
  EXPECT_EQ(factory()->name(), "random");
}

// The bf16 path (model/reduced_precision.h) at the ViT-B/16 shape: logits within cosine 0.999 of
// the float32 path for the same frames, the run's own float32 modules untouched, and a float32
// stream on the same run still exact. Runs wherever bf16 runs (slowly without AMX/AVX512-BF16).
TEST(StreamingPredictor, Bf16PathAgreesWithFp32AtTheVitB16Shape) {
  torch::manual_seed(0);
  auto encoders = model::FrozenEncoders::make_random_vitb16(1, torch::kCPU);
  model::PredictorConfig config;
  model::GazePredictor head(config);
  head->eval();
  auto run = std::make_shared<model::PredictorRun>(
      model::PredictorRun{"", nlohmann::json::object(), config, std::move(encoders), head, 16.0});
  const auto f = frames(3, 160, 120);
  torch::InferenceMode guard;
  const auto text = run->encoders.encode_text("pick up the red cup");
  auto reduced = model::reduced_precision(*run, torch::kBFloat16);
  ASSERT_EQ(reduced, model::reduced_precision(*run, torch::kBFloat16));  // made once per run
  std::vector<torch::Tensor> full, half;
  model::ClipVisionModel vision = run->encoders.clip().vision;
  for (const auto& frame : f) {
    const auto pixels =
        model::predictor_pixels(torch::from_blob(const_cast<std::uint8_t*>(frame.data.data()),
                                                 {frame.height, frame.width, 3}, torch::kUInt8),
                                224);
    full.push_back(
        run->head->condition_frame(vision->forward(pixels).last_hidden_state, text.tokens, text.mask));
    half.push_back(reduced->head->condition_frame(reduced->vision->forward(pixels),
                                                  text.tokens.to(torch::kBFloat16), text.mask));
  }
  const auto logits32 = run->head->fuse_and_decode(torch::stack(full, 1)).flatten();
  const auto logits16 = reduced->head->fuse_and_decode(torch::stack(half, 1)).to(torch::kFloat32).flatten();
  EXPECT_EQ(run->head->parameters()[0].scalar_type(), torch::kFloat32);
  const double cosine = torch::cosine_similarity(logits32, logits16, 0).item<double>();
  EXPECT_GE(cosine, 0.999);
  RecordProperty("logits_cosine", std::to_string(cosine));

  if (model::inference_dtype(torch::kCPU) != torch::kBFloat16) GTEST_SKIP() << "no fast bf16 on this CPU";
  StreamingPredictor b16(run), f32(run, fp32());
  EXPECT_EQ(b16.dtype(), torch::kBFloat16);
  EXPECT_NE(b16.kernels().find("bf16"), std::string::npos);
  b16.set_instruction("pick up the red cup");
  f32.set_instruction("pick up the red cup");
  for (const auto& frame : f) {
    b16.step(frame.view());
    f32.step(frame.view());
  }
  const auto p16 = torch::from_blob(const_cast<float*>(b16.last_probabilities().data()), {224 * 224});
  const auto p32 = torch::from_blob(const_cast<float*>(f32.last_probabilities().data()), {224 * 224});
  EXPECT_GE(torch::cosine_similarity(p16, p32, 0).item<double>(), 0.999);
}

}  // namespace
}  // namespace gp::runtime
