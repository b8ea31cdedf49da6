// labels: unit;model
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>

#include "core/error.h"
#include "model/predictor.h"

namespace gp::model {
namespace {

PredictorConfig small_config() {
  PredictorConfig c;
  c.vision_width = 24;
  c.text_width = 16;
  c.fusion_dim = 32;
  c.cond_ffn = 64;
  c.fusion_ffn = 64;
  c.upsampler_channels = {16, 8, 8, 4};
  return c;
}

// The spec is the paper's "~2.9M trainable parameters": within 5%, not the count the code
// happens to give.
TEST(Predictor, ViTB16ParameterCountIsThePapers) {
  PredictorConfig c;  // defaults: ViT-B/16 widths 768 / 512
  const auto n = predictor_parameter_count(c);
  EXPECT_GT(n, 2.9e6 * 0.95);
  EXPECT_LT(n, 2.9e6 * 1.05);
}

TEST(Predictor, ForwardShapesAndStages) {
  torch::manual_seed(0);
  GazePredictor m(small_config());
  m->eval();
  auto vision = torch::randn({2, 3, 197, 24});
  auto text = torch::randn({2, 5, 16});
  auto mask = torch::ones({2, 5}, torch::kBool);
  auto logits = m->forward(vision, text, mask);
  EXPECT_EQ(logits.sizes(), (std::vector<int64_t>{2, 224, 224}));
  // forward == condition_frame per frame + fuse_and_decode; CLS is dropped.
  std::vector<torch::Tensor> frames;
  for (int n = 0; n < 3; ++n)
    frames.push_back(m->condition_frame(vision.select(1, n).slice(1, 1), text, mask));
  auto cond = torch::stack(frames, 1);
  EXPECT_EQ(cond.sizes(), (std::vector<int64_t>{2, 3, 196, 32}));
  EXPECT_TRUE(torch::allclose(m->fuse_and_decode(cond), logits, 1e-5, 1e-5));
}

TEST(Predictor, PaddedTextTokensAreIgnored) {
  torch::manual_seed(1);
  GazePredictor m(small_config());
  m->eval();
  auto vision = torch::randn({1, 196, 24});
  auto text = torch::randn({1, 6, 16});
  auto mask = torch::tensor({1, 1, 1, 0, 0, 0}).to(torch::kBool).view({1, 6});
  auto a = m->condition_frame(vision, text, mask);
  auto text2 = text.clone();
  text2.slice(1, 3) = torch::randn({1, 3, 16}) * 10;
  EXPECT_TRUE(torch::allclose(a, m->condition_frame(vision, text2, mask), 1e-5, 1e-5));
  auto all = torch::ones({1, 6}, torch::kBool);
  EXPECT_FALSE(torch::allclose(a, m->condition_frame(vision, text2, all), 1e-3, 1e-3));
}

TEST(Predictor, TemporalOrderMatters) {
  torch::manual_seed(2);
  GazePredictor m(small_config());
  m->eval();
  auto frames = torch::randn({1, 3, 196, 32});
  auto flipped = frames.flip({1});
  EXPECT_FALSE(torch::allclose(m->fuse_and_decode(frames), m->fuse_and_decode(flipped), 1e-4, 1e-4));
}

TEST(Predictor, WeightsRoundTripAndMismatchIsAUserError) {
  torch::manual_seed(3);
  GazePredictor a(small_config());
  const auto path = std::filesystem::temp_directory_path() / "gp_test_predictor_weights.pt";
  save_predictor_weights(a, path);
  torch::manual_seed(4);
  GazePredictor b(small_config());
  load_predictor_weights(b, path);
  auto pa = a->parameters(), pb = b->parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::equal(pa[i], pb[i]));
  auto other = small_config();
  other.fusion_ffn = 48;
  GazePredictor c(other);
  EXPECT_THROW(load_predictor_weights(c, path), UserError);
  std::filesystem::remove(path);
  EXPECT_THROW(load_predictor_weights(c, path), UserError);
}

TEST(Predictor, ConfigJson) {
  auto c = small_config();
  auto back = PredictorConfig::from_json(c.to_json());
  EXPECT_EQ(back.to_json(), c.to_json());
  EXPECT_EQ(back.output_size(), 224);
  EXPECT_THROW(PredictorConfig::from_json({{"fusion_dim", -1}}), UserError);
  EXPECT_THROW(PredictorConfig::from_json({{"fusion_dim", 30}}), UserError);  // not divisible by 4 heads
}

}  // namespace
}  // namespace gp::model

#include "model/predictor_run.h"

namespace gp::model {
namespace {

TEST(PredictorRun, ClipParameterCountMatchesBuiltModules) {
  auto c = FrozenEncoders::tiny_config();
  auto clip = make_random_clip(c, 1, false);
  std::int64_t n = 0;
  for (const auto& p : clip.vision->parameters()) n += p.numel();
  for (const auto& p : clip.text->parameters()) n += p.numel();
  EXPECT_EQ(clip_parameter_count(c), n);
  // ViT-B/16 towers: 85.8M vision + 63.2M text (+0.66M projections not counted).
  EXPECT_NEAR(static_cast<double>(clip_parameter_count(vit_b16_config())), 148.97e6, 0.05e6);
}

TEST(PredictorRun, TinyEncodersShapesAndIdentity) {
  auto a = FrozenEncoders::make_tiny(5, torch::kCPU);
  auto b = FrozenEncoders::make_tiny(5, torch::kCPU);
  auto c = FrozenEncoders::make_tiny(6, torch::kCPU);
  EXPECT_EQ(a.identity(), b.identity());
  EXPECT_NE(a.identity(), c.identity());
  ImageRGB8 img(100, 80);
  auto v = a.encode_images({img, img});
  EXPECT_EQ(v.sizes(), (std::vector<int64_t>{2, 196, 128}));
  auto t = a.encode_text("stack red bowls");
  EXPECT_EQ(t.tokens.size(0), 1);
  EXPECT_EQ(t.tokens.size(2), 64);
  EXPECT_EQ(t.mask.size(1), t.tokens.size(1));
  EXPECT_FALSE(torch::allclose(t.tokens, a.encode_text("stack yellow bowls").tokens));
}

}  // namespace
}  // namespace gp::model
