// labels: model
// FastClipVision (model/clip_fast.h) against the module it copies: the same function in float32
// for every activation, within bf16 rounding (cosine >= 0.999) at the ViT-B/16 shape, and the
// same shape errors.
#include <gtest/gtest.h>

#include "core/cpu_features.h"
#include "core/error.h"
#include "model/clip.h"
#include "model/clip_fast.h"
#include "model/device.h"
#include "model/packed_linear.h"

using namespace gp::model;

namespace {

torch::Tensor pixels(std::int64_t batch, std::int64_t size) {
  torch::manual_seed(7);
  return torch::randn({batch, 3, size, size});
}

double cosine(const torch::Tensor& a, const torch::Tensor& b) {
  return torch::cosine_similarity(a.to(torch::kFloat32).flatten(), b.to(torch::kFloat32).flatten(), 0)
      .item<double>();
}

}  // namespace

TEST(FastClipVision, EqualsTheModuleInFloat32ForEveryActivation) {
  for (const char* act : {"quick_gelu", "gelu", "gelu_new"}) {
    ClipConfig config = tiny_clip_config();
    config.vision.hidden_act = act;
    auto clip = make_random_clip(config, 3, false);
    FastClipVision fast(clip.vision, torch::kFloat32, torch::kCPU);
    torch::InferenceMode guard;
    const auto x = pixels(2, config.vision.image_size);
    const auto want = clip.vision->forward(x).last_hidden_state;  // [2,17,32]
    const auto got = fast.forward(x);
    ASSERT_EQ(got.sizes(), want.sizes()) << act;
    EXPECT_LT((got - want).abs().max().item<double>(), 1e-4) << act;
  }
}

TEST(FastClipVision, Bf16WithinRoundingAtTheVitB16Shape) {
  auto clip = make_random_clip(vit_b16_config(), 1, false);
  FastClipVision fast(clip.vision, torch::kBFloat16, torch::kCPU);
  EXPECT_EQ(fast.dtype(), torch::kBFloat16);
  torch::InferenceMode guard;
  const auto x = pixels(2, 224);
  const auto want = clip.vision->forward(x).last_hidden_state;  // [2,197,768] float32
  const auto got = fast.forward(x);
  ASSERT_EQ(got.sizes(), want.sizes());
  EXPECT_EQ(got.scalar_type(), torch::kBFloat16);
  const double c = cosine(got, want);
  EXPECT_GE(c, 0.999);
  RecordProperty("cosine", std::to_string(c));
  // The copy owns its weights: changing the module afterwards changes nothing.
  clip.vision->encoder->layers[0]->as<ClipEncoderLayerImpl>()->mlp->fc1->weight.mul_(0);
  EXPECT_TRUE(torch::equal(fast.forward(x), got));
}

TEST(FastClipVision, RejectsTheWrongPixelShape) {
  auto clip = make_random_clip(tiny_clip_config(), 3, false);
  FastClipVision fast(clip.vision, torch::kFloat32, torch::kCPU);
  torch::InferenceMode guard;
  EXPECT_THROW(fast.forward(torch::zeros({1, 3, 16, 16})), gp::UserError);
  EXPECT_THROW(fast.forward(torch::zeros({3, 32, 32})), gp::UserError);
}

TEST(InferenceDtype, Bf16OnlyWhereItIsFast) {
  EXPECT_EQ(inference_dtype(torch::kCPU, false), torch::kFloat32);
  const auto want = gp::cpu_features().fast_bf16() ? torch::kBFloat16 : torch::kFloat32;
  EXPECT_EQ(inference_dtype(torch::kCPU, true), want);
  EXPECT_EQ(kernels_description(torch::kCPU, torch::kFloat32), "cpu fp32");
  if (gp::cpu_features().fast_bf16()) {
    const std::string gemm = PackedLinear::supported() ? "oneDNN + packed AMX GEMMs" : "oneDNN";
    EXPECT_EQ(kernels_description(torch::kCPU, torch::kBFloat16),
              "cpu bf16 (" + gemm + ", " + gp::cpu_features().bf16_unit() + ")");
  }
}
