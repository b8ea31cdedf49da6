// GPU checks (label gpu; `GP_TEST_LABELS=gpu bash scripts/test.sh`, scripts/gpu-check.sh): the
// streaming step on CUDA equals the CPU step for the same weights, in fp32 and in bf16, and the
// CUDA benchmark runs. Without a CUDA device each test is skipped (visible in ctest), unless
// GP_REQUIRE_GPU is set (scripts/gpu-check.sh sets it), where that is a failure.
//
// Tolerances (tiny random-weight run, 224x224 frames, soft-argmax readout in frame pixels):
//   fp32: |raw gaze| <= 0.5 px, |confidence| <= 1e-3 (cuDNN may use TF32 for the patch
//         convolution, and reductions run in another order);
//   bf16: |raw gaze| <= 3 px, |confidence| <= 0.05 (bf16 keeps 8 mantissa bits; the head's
//         logits over 224x224 cells are rounded before the softmax).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>

#include "runtime/streaming_predictor.h"

namespace gp::runtime {
namespace {

#define GP_REQUIRE_CUDA()                                            \
  do {                                                               \
    if (!torch::cuda::is_available()) {                              \
      if (std::getenv("GP_REQUIRE_GPU") != nullptr)                  \
        FAIL() << "GP_REQUIRE_GPU is set but CUDA is not available"; \
      GTEST_SKIP() << "no CUDA device";                              \
    }                                                                \
  } while (0)

// The same weights on any device: the towers and the head are drawn on the CPU from fixed
// seeds, then moved.
std::shared_ptr<model::PredictorRun> tiny_run(torch::Device device) {
  auto encoders = model::FrozenEncoders::make_tiny(5, device);
  model::PredictorConfig config;
  config.vision_width = static_cast<int>(encoders.vision_width());
  config.text_width = static_cast<int>(encoders.text_width());
  torch::manual_seed(3);
  model::GazePredictor head(config);
  head->to(device);
  head->eval();
  return std::make_shared<model::PredictorRun>(
      model::PredictorRun{"", nlohmann::json::object(), config, std::move(encoders), head, 16.0});
}

void compare_devices(bool bf16, double gaze_tol, double conf_tol) {
  GP_REQUIRE_CUDA();
  std::mt19937 rng(11);
  std::vector<ImageRGB8> frames;
  for (int i = 0; i < 6; ++i) {
    ImageRGB8 f(224, 224);
    for (auto& p : f.data) p = static_cast<std::uint8_t>(rng());
    frames.push_back(std::move(f));
  }
  StreamingOptions so, reference;
  so.bf16 = bf16;
  reference.bf16 = false;  // CUDA (fp32 or bf16) against the CPU's float32 step
  StreamingPredictor cpu(tiny_run(torch::kCPU), reference), cuda(tiny_run(torch::kCUDA), so);
  cpu.set_instruction("stack the yellow bowls");
  cuda.set_instruction("stack the yellow bowls");
  double worst_gaze = 0.0, worst_conf = 0.0;
  for (const ImageRGB8& f : frames) {
    const GazeStep a = cpu.step(f.view()), b = cuda.step(f.view());
    worst_gaze = std::max(worst_gaze, std::hypot(a.raw.x - b.raw.x, a.raw.y - b.raw.y));
    worst_conf = std::max(worst_conf, std::abs(a.confidence - b.confidence));
  }
  std::printf("%s: max |raw gaze| difference %.4g px, max |confidence| difference %.4g\n",
              bf16 ? "bf16" : "fp32", worst_gaze, worst_conf);
  EXPECT_LE(worst_gaze, gaze_tol);
  EXPECT_LE(worst_conf, conf_tol);
}

TEST(Gpu, StreamingStepCudaEqualsCpuFp32) { compare_devices(false, 0.5, 1e-3); }

TEST(Gpu, StreamingStepCudaBf16CloseToCpu) { compare_devices(true, 3.0, 0.05); }

TEST(Gpu, CudaBenchRuns) {
  GP_REQUIRE_CUDA();
  const char* bin = std::getenv("GP_BIN_DIR");
  ASSERT_NE(bin, nullptr) << "GP_BIN_DIR";
  const std::string cmd =
      std::string(bin) + "/gazeprompt bench --json --repetitions 2 --filter step_vitb16_cuda runtime";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), p)) out += buf.data();
  const int rc = pclose(p);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("runtime/step_vitb16_cuda_bf16"), std::string::npos) << out;
  EXPECT_NE(out.find("runtime/step_vitb16_cuda_fp32"), std::string::npos) << out;
}

}  // namespace
}  // namespace gp::runtime
