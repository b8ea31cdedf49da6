// GPU checks (label gpu; `GP_TEST_LABELS=gpu bash scripts/test.sh`, scripts/gpu-check.sh): the
// streaming step on CUDA equals the CPU step for the same weights, in fp32 and in bf16; the
// CUDA graph step equals the eager CUDA step; the CUDA benchmark runs. Without a CUDA device each
// test is skipped (visible in ctest), unless GP_REQUIRE_GPU is set (scripts/gpu-check.sh sets
// it), where that is a failure.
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

#include "runtime/cuda_graph.h"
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

// The CUDA graph replays what the eager CUDA step computes: same probabilities step for step,
// across a reset, an instruction with another token count (recapture), one with the same count
// (copied into the captured buffers) and a new frame size (recapture).
TEST(Gpu, CudaGraphStepEqualsTheEagerStep) {
  GP_REQUIRE_CUDA();
  ASSERT_TRUE(CapturedStep::available()) << "this build has no CUDA graphs";
  StreamingOptions graph_opts, eager_opts;
  eager_opts.cuda_graph = false;
  StreamingPredictor graph(tiny_run(torch::kCUDA), graph_opts), eager(tiny_run(torch::kCUDA), eager_opts);
  EXPECT_TRUE(graph.uses_cuda_graph());
  EXPECT_FALSE(eager.uses_cuda_graph());
  std::mt19937 rng(5);
  auto frame = [&](int w, int h) {
    ImageRGB8 f(w, h);
    for (auto& p : f.data) p = static_cast<std::uint8_t>(rng());
    return f;
  };
  const std::vector<std::string> instructions = {"stack the yellow bowls", "stack the yellow bowls",
                                                 "open the drawer", "close the drawer",
                                                 "put the red cup in the bowl on the left"};
  double worst = 0.0;
  for (int i = 0; i < 14; ++i) {
    if (i == 7) {
      graph.reset();
      eager.reset();
    }
    const std::string& text = instructions[static_cast<std::size_t>(i / 3) % instructions.size()];
    graph.set_instruction(text);
    eager.set_instruction(text);
    const ImageRGB8 f = i < 10 ? frame(224, 224) : frame(320, 240);
    graph.step(f.view());
    eager.step(f.view());
    const auto& a = graph.last_probabilities();
    const auto& b = eager.last_probabilities();
    for (std::size_t k = 0; k < a.size(); ++k)
      worst = std::max(worst, static_cast<double>(std::abs(a[k] - b[k])));
  }
  std::printf("CUDA graph vs eager: max |probability| difference %.3g\n", worst);
  EXPECT_LE(worst, 1e-6);
}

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
