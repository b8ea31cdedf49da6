// labels: model
// PackedLinear (model/packed_linear.h) against the same product computed in float32 from the
// same bf16 operands: every epilogue, shapes with a partial column block and several row
// chunks, one and two threads, the 2x2 upsampling store; FastClipVision taking the packed path
// where it exists; FastDecoder (model/reduced_precision.h) against the head's own decoder.
#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include "model/clip.h"
#include "model/clip_fast.h"
#include "model/packed_linear.h"
#include "model/predictor.h"
#include "model/reduced_precision.h"

using namespace gp::model;

namespace {

struct Case {
  std::int64_t rows, k, n;
};

// Largest |got - want| relative to bf16's rounding of want (1 = half an ulp of the largest value).
double error_in_bf16_ulps(const torch::Tensor& got, const torch::Tensor& want) {
  const double scale = want.abs().max().item<double>() * std::ldexp(1.0, -8);
  return (got.to(torch::kFloat32) - want).abs().max().item<double>() / scale;
}

}  // namespace

TEST(PackedLinear, EqualsTheFloat32ProductOfTheSameOperandsForEveryEpilogue) {
  if (!PackedLinear::supported()) GTEST_SKIP() << "no AMX-BF16 on this CPU: the packed path is not used";
  torch::InferenceMode guard;
  torch::manual_seed(3);
  const int saved_threads = at::get_num_threads();
  for (const Case c :
       {Case{1, 32, 16}, Case{197, 768, 2304}, Case{300, 64, 40}, Case{5, 34, 130}, Case{600, 96, 64}}) {
    const auto x = torch::randn({c.rows, c.k}).to(torch::kBFloat16);
    const auto w = (torch::randn({c.n, c.k}) / std::sqrt(static_cast<double>(c.k))).to(torch::kBFloat16);
    const auto b = torch::randn({c.n}).to(torch::kBFloat16);
    const PackedLinear layer(w, b);
    EXPECT_EQ(layer.in_features(), c.k);
    EXPECT_EQ(layer.out_features(), c.n);
    const auto want = at::linear(x.to(torch::kFloat32), w.to(torch::kFloat32), b.to(torch::kFloat32));
    const auto residual = torch::randn({c.rows, c.n}).to(torch::kBFloat16);
    for (int threads : {1, 2}) {
      at::set_num_threads(threads);
      const std::string what = std::to_string(c.rows) + "x" + std::to_string(c.k) + "x" +
                               std::to_string(c.n) + ", " + std::to_string(threads) + " threads";
      const auto plain = layer.forward(x);
      ASSERT_EQ(plain.sizes(), want.sizes()) << what;
      EXPECT_EQ(plain.scalar_type(), torch::kBFloat16);
      EXPECT_LE(error_in_bf16_ulps(plain, want), 1.01) << what;
      EXPECT_LE(error_in_bf16_ulps(layer.forward(x, PackedLinear::Epilogue::kSilu), at::silu(want)), 1.01)
          << what;
      auto sum = residual.clone();
      layer.forward_add_(x, sum);
      EXPECT_LE(error_in_bf16_ulps(sum, residual.to(torch::kFloat32) + want), 1.01) << what;
      // Leading dimensions are kept.
      EXPECT_EQ(layer.forward(x.view({1, c.rows, c.k})).sizes(), (std::vector<std::int64_t>{1, c.rows, c.n}));
    }
  }
  at::set_num_threads(saved_threads);
}

TEST(PackedLinear, WithoutBiasAddsNothingAndMisuseIsAnInternalCheck) {
  if (!PackedLinear::supported()) GTEST_SKIP() << "no AMX-BF16 on this CPU";
  const PackedLinear layer(torch::ones({16, 8}), {});
  torch::InferenceMode guard;
  EXPECT_TRUE(torch::equal(layer.forward(torch::ones({4, 8}, torch::kBFloat16)),
                           torch::full({4, 16}, 8.0, torch::kBFloat16)));
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(PackedLinear(torch::zeros({8, 3}), {}), "K must be even");
  EXPECT_DEATH(layer.forward(torch::zeros({4, 8})), "CPU bf16");
  EXPECT_DEATH(layer.forward(torch::zeros({4, 6}, torch::kBFloat16)), "CPU bf16");
}

TEST(PackedLinear, FastClipVisionUsesItInBf16WhereTheCpuHasAmx) {
  auto clip = make_random_clip(tiny_clip_config(), 3, false);
  EXPECT_EQ(FastClipVision(clip.vision, torch::kBFloat16, torch::kCPU).fused_kernels(),
            PackedLinear::supported());
  EXPECT_FALSE(FastClipVision(clip.vision, torch::kFloat32, torch::kCPU).fused_kernels());
}

TEST(PackedLinear, Upsample2xIsTheStride2TransposedConvolutionWithItsGelu) {
  if (!PackedLinear::supported()) GTEST_SKIP() << "no AMX-BF16 on this CPU";
  torch::InferenceMode guard;
  torch::manual_seed(9);
  const std::int64_t b = 2, cin = 32, cout = 16, h = 5, w = 7;
  const auto x = torch::randn({b, cin, h, w}).to(torch::kBFloat16).to(torch::kFloat32);  // NCHW
  const auto weight = (torch::randn({cin, cout, 2, 2}) * 0.2).to(torch::kBFloat16).to(torch::kFloat32);
  const auto bias = torch::randn({cout}).to(torch::kBFloat16).to(torch::kFloat32);
  const auto want = at::gelu(at::conv_transpose2d(x, weight, bias, 2)).permute({0, 2, 3, 1});  // [B,2H,2W,C]
  const PackedLinear layer(weight.permute({2, 3, 1, 0}).reshape({4 * cout, cin}), bias.repeat({4}));
  const auto rows = x.permute({0, 2, 3, 1}).reshape({b * h * w, cin}).to(torch::kBFloat16);
  const auto got = layer.forward_upsample2x(rows, b, h, w, PackedLinear::Epilogue::kGelu);
  ASSERT_EQ(got.sizes(), want.sizes());
  EXPECT_LE(error_in_bf16_ulps(got, want), 1.01);
}

TEST(FastDecoder, EqualsTheHeadsDecoderWithinBf16Rounding) {
  if (!FastDecoder::supported(PredictorConfig{})) GTEST_SKIP() << "no AMX-BF16 on this CPU";
  torch::InferenceMode guard;
  torch::manual_seed(4);
  GazePredictor head(PredictorConfig{});
  head->eval();
  const FastDecoder fast(head);
  const auto tokens = torch::randn({2, 196, 256});
  const auto want = head->decode(tokens);                      // float32
  const auto got = fast.forward(tokens.to(torch::kBFloat16));  // [2,224,224] float32
  ASSERT_EQ(got.sizes(), want.sizes());
  EXPECT_EQ(got.scalar_type(), torch::kFloat32);
  const double cosine = torch::cosine_similarity(got.flatten(), want.flatten(), 0).item<double>();
  EXPECT_GE(cosine, 0.999);
  // The same as the bf16 copy the streaming step used before (copy_head + decode), to bf16 rounding.
  auto copy = copy_head(head, torch::kBFloat16, torch::kCPU);
  const auto before = copy->decode(tokens.to(torch::kBFloat16));
  EXPECT_GE(torch::cosine_similarity(got.flatten(), before.flatten(), 0).item<double>(), 0.999);
  RecordProperty("cosine_vs_fp32", std::to_string(cosine));
}

TEST(FastFusion, EqualsTheHeadsFusionWithinBf16Rounding) {
  if (!FastFusion::supported(PredictorConfig{})) GTEST_SKIP() << "no AMX-BF16 on this CPU";
  torch::InferenceMode guard;
  torch::manual_seed(6);
  GazePredictor head(PredictorConfig{});
  head->eval();
  const FastFusion fast(head);
  const auto frames = torch::randn({1, 3, 196, 256});
  const auto want = head->fuse(frames);                        // float32 [1,196,256]
  const auto got = fast.forward(frames.to(torch::kBFloat16));  // bf16
  ASSERT_EQ(got.sizes(), want.sizes());
  EXPECT_EQ(got.scalar_type(), torch::kBFloat16);
  const double cosine =
      torch::cosine_similarity(got.to(torch::kFloat32).flatten(), want.flatten(), 0).item<double>();
  EXPECT_GE(cosine, 0.999);
  RecordProperty("cosine_vs_fp32", std::to_string(cosine));
}
