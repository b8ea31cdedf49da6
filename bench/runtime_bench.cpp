// `gazeprompt bench runtime`: per-step latency of the streaming gaze predictor at the ViT-B/16
// shape with random weights (paper `app:latency`): encode the newest frame (CLIP ViT-B/16 +
// condition_frame), fuse_and_decode over the N=3 rolling cache, softmax + 3x3 soft-argmax + EMA.
// The instruction is encoded once before timing. The PyTorch/transformers reference with the
// same rolling cache is bench/runtime_ref.py (run it right after, see docs/perf/serve.md).
//   runtime/step_vitb16_cpu_fp32          CPU, float32 (the run's own modules)
//   runtime/step_vitb16_cpu_bf16          CPU, bf16 (FastClipVision + bf16 head), when the CPU has
//                                         AMX-BF16 or AVX512-BF16
//   runtime/step_vitb16_cpu_bf16_unpacked the same without PackedLinear (model/packed_linear.h)
//                                         anywhere: at::linear in the vision tower, the bf16 head's
//                                         own fusion and decoder; only where PackedLinear runs
//   runtime/step_vitb16_cuda_bf16|fp32    when CUDA is available: the step as a CUDA graph where the
//                                         build has them (runtime/cuda_graph.h)
//   runtime/step_vitb16_cuda_bf16_eager   the same without the graph
//   runtime/step_vitb16_cpu_async_caller  caller-side cost of next() with the AsyncCue worker
// Args: [threads (default: torch's default)]
#include <torch/torch.h>

#include <cstdio>
#include <random>

#include "bench/harness.h"
#include "model/device.h"
#include "model/packed_linear.h"
#include "model/reduced_precision.h"
#include "runtime/async_cue.h"
#include "runtime/gaze_cue.h"
#include "runtime/streaming_predictor.h"

namespace {

std::shared_ptr<gp::model::PredictorRun> vitb16_run(torch::Device device) {
  torch::manual_seed(0);
  auto encoders = gp::model::FrozenEncoders::make_random_vitb16(1, device);
  gp::model::PredictorConfig config;  // Dv 768, Dt 512, D 256, N 3
  gp::model::GazePredictor head(config);
  head->to(device);
  head->eval();
  return std::make_shared<gp::model::PredictorRun>(
      gp::model::PredictorRun{"", nlohmann::json::object(), config, std::move(encoders), head, 16.0});
}

gp::ImageRGB8 random_frame(int seed) {
  std::mt19937 rng(seed);
  gp::ImageRGB8 f(224, 224);
  for (auto& p : f.data) p = static_cast<std::uint8_t>(rng());
  return f;
}

void run_suite(gp::bench::Reporter& r, const std::vector<std::string>& args) {
  if (!args.empty()) torch::set_num_threads(std::stoi(args[0]));
  const nlohmann::json common = {{"model", "ViT-B/16 + head (random weights)"},
                                 {"frames", 3},
                                 {"torch_threads", torch::get_num_threads()},
                                 {"torch", TORCH_VERSION}};
  std::vector<gp::ImageRGB8> frames;
  for (int i = 0; i < 8; ++i) frames.push_back(random_frame(i));

  struct Mode {
    std::string name;
    torch::Device device;
    bool bf16;
    bool unpacked = false;
    bool cuda_graph = true;
  };
  std::vector<Mode> modes = {{"runtime/step_vitb16_cpu_fp32", torch::kCPU, false}};
  if (gp::model::inference_dtype(torch::kCPU) == torch::kBFloat16) {
    modes.push_back({"runtime/step_vitb16_cpu_bf16", torch::kCPU, true});
    if (gp::model::PackedLinear::supported())
      modes.push_back({"runtime/step_vitb16_cpu_bf16_unpacked", torch::kCPU, true, true});
  }
  if (torch::cuda::is_available()) {
    modes.push_back({"runtime/step_vitb16_cuda_bf16", torch::kCUDA, true});
    modes.push_back({"runtime/step_vitb16_cuda_fp32", torch::kCUDA, false});
    modes.push_back({"runtime/step_vitb16_cuda_bf16_eager", torch::kCUDA, true, false, false});
  }
  for (const Mode& m : modes) {
    if (!r.selected(m.name)) continue;
    auto run = vitb16_run(m.device);
    if (m.unpacked) {
      // The stream takes the run's reduced copies when their dtype matches, so these are used.
      run->reduced = std::make_shared<gp::model::ReducedPrecision>(gp::model::ReducedPrecision{
          torch::kBFloat16,
          std::make_shared<const gp::model::FastClipVision>(run->encoders.clip().vision, torch::kBFloat16,
                                                            m.device, /*allow_packed=*/false),
          gp::model::copy_head(run->head, torch::kBFloat16, m.device)});
    }
    gp::runtime::StreamingOptions so;
    so.bf16 = m.bf16;
    so.cuda_graph = m.cuda_graph;
    gp::runtime::StreamingPredictor stream(run, so);
    stream.set_instruction("pick up the red cup and put it in the bowl");
    std::size_t k = 0;
    for (int i = 0; i < 3; ++i) stream.step(frames[k++ % frames.size()].view());  // warm-up, fills the cache
    gp::runtime::GazeStep last;
    nlohmann::json extra = common;
    extra["device"] = m.device.str();
    extra["dtype"] = m.bf16 ? "bf16" : "fp32";
    extra["kernels"] = stream.kernels();
    extra["cuda_graph"] = stream.uses_cuda_graph();
    extra["packed_linear"] =
        !m.unpacked && m.bf16 && m.device.is_cpu() && gp::model::PackedLinear::supported();
    double encode_ms = 0, fuse_ms = 0, readout_ms = 0;
    int steps = 0;
    r.time_ns(
        m.name,
        [&] {
          last = stream.step(frames[k++ % frames.size()].view());
          encode_ms += last.encode_ms;
          fuse_ms += last.fuse_ms;
          readout_ms += last.readout_ms;
          ++steps;
        },
        extra, 7);
    if (steps > 0) {
      std::fprintf(stderr, "%s: mean encode %.2f ms, fuse+decode %.2f ms, readout %.2f ms over %d steps\n",
                   m.name.c_str(), encode_ms / steps, fuse_ms / steps, readout_ms / steps, steps);
    }
  }

  const std::string async_name = "runtime/step_vitb16_cpu_async_caller";
  if (r.selected(async_name)) {
    auto run = vitb16_run(torch::kCPU);
    gp::runtime::AsyncCue cue(std::make_unique<gp::runtime::GazeCue>(run));
    cue.set_instruction("pick up the red cup and put it in the bowl");
    std::vector<double> samples;
    for (int i = 0; i < 12; ++i) {
      cue.wait_idle();  // a robot step is longer than the prediction
      const auto t0 = std::chrono::steady_clock::now();
      gp::bench::do_not_optimize(cue.next(frames[i % frames.size()].view(), 0.1 * i).point.has_value());
      samples.push_back(
          std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count());
    }
    nlohmann::json extra = common;
    extra["note"] = "time next() takes on the caller's thread; the cue returned is frame k-1's";
    r.record(async_name, "ns", samples, extra);
  }
}

const bool registered = gp::bench::register_suite(
    "runtime", "streaming gaze predictor per-step latency at ViT-B/16 (random weights)", run_suite);

}  // namespace
