// Suite "model": the CLIP vision tower at the openai/clip-vit-base-patch16 shape (random
// weights), batch 1 and 64, fp32 and bf16, on CPU (and CUDA with --device cuda).
//   gazeprompt bench model [threads=N] [device=cpu|cuda] [big_reps=R] --json
// Records carry gflop (per call, 2 flops per multiply-add); rate = gflop / median.
//   clip_vision_b16/<device>/<fp32|bf16>/b<B>   the ClipVisionModel module (model/clip.h)
//   clip_vision_b16_fast/<device>/bf16/b<B>     FastClipVision in bf16 (model/clip_fast.h), what the
//                                               streaming step and the feature cache run
//   clip_vision_b16_fast_unpacked/cpu/bf16/b<B> the same with at::linear instead of PackedLinear
//                                               (only where PackedLinear runs: AMX-BF16)
// bench/model_bench_compare.py runs transformers' CLIPVisionModel on the same shapes in the
// same run and prints the ratios (docs/perf/model.md).
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench/harness.h"
#include "model/clip.h"
#include "model/clip_fast.h"

namespace {

// Forward FLOPs of the vision tower (matmuls and attention; norms/activations excluded).
double vision_gflop(const gp::model::ClipVisionConfig& c, std::int64_t batch) {
  const double t = static_cast<double>(c.num_positions()), d = static_cast<double>(c.hidden_size);
  const double f = static_cast<double>(c.intermediate_size), p = static_cast<double>(c.patch_size);
  const double per_layer = 2 * t * (4 * d * d + 2 * d * f) + 4 * t * t * d;
  const double patch = 2.0 * c.num_patches() * d * (c.num_channels * p * p);
  return batch * (c.num_hidden_layers * per_layer + patch) / 1e9;
}

void run(gp::bench::Reporter& rep, const std::vector<std::string>& args) {
  int threads = 0, big_reps = 2;
  std::string device_name = "cpu";
  for (const auto& a : args) {  // key=value
    const auto eq = a.find('=');
    const std::string key = a.substr(0, eq), value = eq == std::string::npos ? "" : a.substr(eq + 1);
    if (key == "threads")
      threads = std::stoi(value);
    else if (key == "device")
      device_name = value;
    else if (key == "big_reps")
      big_reps = std::stoi(value);
    else
      throw std::invalid_argument("bench model: unknown argument '" + a + "' (threads=, device=, big_reps=)");
  }
  if (threads > 0) torch::set_num_threads(threads);
  const torch::Device device(device_name);
  const auto config = gp::model::vit_b16_config();
  auto enc = gp::model::make_random_clip(config, 0, false);
  auto vision = enc.vision;
  const gp::model::FastClipVision fast(vision, torch::kBFloat16, device);
  const gp::model::FastClipVision unpacked(vision, torch::kBFloat16, device, /*allow_packed=*/false);
  struct Variant {
    std::string name;
    torch::Dtype dtype;
    const gp::model::FastClipVision* fast;
  };
  for (const Variant& v : {Variant{"clip_vision_b16", torch::kFloat32, nullptr},
                           Variant{"clip_vision_b16", torch::kBFloat16, nullptr},
                           Variant{"clip_vision_b16_fast", torch::kBFloat16, &fast},
                           Variant{"clip_vision_b16_fast_unpacked", torch::kBFloat16, &unpacked}}) {
    if (v.fast == &unpacked && !fast.fused_kernels()) continue;  // the same as clip_vision_b16_fast
    const auto dtype = v.dtype;
    if (!v.fast) vision->to(device, dtype);
    const std::string dt = dtype == torch::kFloat32 ? "fp32" : "bf16";
    for (std::int64_t batch : {1, 64}) {
      const std::string name = v.name + "/" + device_name + "/" + dt + "/b" + std::to_string(batch);
      if (!rep.selected(name)) continue;
      torch::InferenceMode guard;
      auto pixels = torch::randn({batch, 3, 224, 224}).to(device, dtype);  // [B, 3, 224, 224]
      auto body = [&] {
        auto out = v.fast ? v.fast->forward(pixels) : vision->forward(pixels).last_hidden_state;
        if (device.is_cuda()) torch::cuda::synchronize();
        gp::bench::do_not_optimize(out.data_ptr());
      };
      const double gflop = vision_gflop(config.vision, batch);
      nlohmann::json extra = {{"batch", batch},
                              {"dtype", dt},
                              {"device", device_name},
                              {"threads", torch::get_num_threads()},
                              {"gflop", gflop}};
      if (batch == 1) {
        rep.time_ns(name, body, extra, 7);
      } else {
        body();  // warm-up
        std::vector<double> samples;
        for (int r = 0; r < big_reps; ++r) {
          const auto t0 = std::chrono::steady_clock::now();
          body();
          samples.push_back(
              std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count());
        }
        std::sort(samples.begin(), samples.end());
        rep.record(name, "ns", samples, extra);
      }
    }
  }
}

const bool registered =
    gp::bench::register_suite("model", "CLIP ViT-B/16 vision tower, batch 1/64, fp32/bf16", run);

}  // namespace
