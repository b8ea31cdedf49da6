// `gazeprompt bench train`: predictor training step and epoch time (cached vs recomputed frozen
// features) and evaluation frames/s, on the synthetic in-memory source with the tiny encoder.
// Args: [episodes_per_task=3] [length=60] [vitb16]: with `vitb16` the epoch comparison uses
// random-weight ViT-B/16 encoders and the paper's head (batch 8, one repetition) and stops there.
#include <torch/torch.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <string>

#include "app/demo.h"
#include "bench/harness.h"
#include "model/predictor_run.h"
#include "train/evaluate.h"
#include "train/feature_cache.h"
#include "train/synthetic_source.h"
#include "train/trainer.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void step_bench(gp::bench::Reporter& r, const std::string& name, gp::model::PredictorConfig cfg, int batch) {
  torch::manual_seed(0);
  gp::model::GazePredictor head(cfg);
  torch::optim::AdamW opt(head->parameters(), torch::optim::AdamWOptions(1e-4));
  auto vis = torch::randn({batch, cfg.num_frames, 196, cfg.vision_width});
  auto txt = torch::randn({batch, 6, cfg.text_width});
  auto msk = torch::ones({batch, 6}, torch::kBool);
  auto target = torch::softmax(torch::randn({batch, 224 * 224}), 1);
  r.time_ns(
      name,
      [&] {
        opt.zero_grad();
        auto loss = -(target * torch::log_softmax(head->forward(vis, txt, msk).flatten(1), 1)).sum(1).mean();
        loss.backward();
        opt.step();
      },
      {{"batch", batch},
       {"trainable_params", head->parameter_count()},
       {"threads", torch::get_num_threads()}},
      5);
}

const bool registered = gp::bench::register_suite(
    "train", "gaze predictor: training step, epoch (cached vs recomputed features), eval frames/s",
    [](gp::bench::Reporter& r, const std::vector<std::string>& args) {
      const int per_task = args.size() > 0 ? std::stoi(args[0]) : 3;
      const int length = args.size() > 1 ? std::stoi(args[1]) : 60;
      const gp::app::DemoOptions demo_opts;
      auto demo = gp::app::demo_predictor_config(demo_opts.head_width);
      const auto tiny = gp::model::FrozenEncoders::tiny_config();
      demo.vision_width = static_cast<int>(tiny.vision.hidden_size);
      demo.text_width = static_cast<int>(tiny.text.hidden_size);
      step_bench(r, "train.step.demo_head.b" + std::to_string(demo_opts.batch_size), demo,
                 demo_opts.batch_size);
      gp::model::PredictorConfig paper;  // ViT-B/16 widths, 2.87M params
      step_bench(r, "train.step.paper_head_vitb16.b8", paper, 8);

      const bool vitb16 = args.size() > 2 && args[2] == "vitb16";
      auto enc = vitb16 ? gp::model::FrozenEncoders::make_random_vitb16(1, torch::kCPU)
                        : gp::model::FrozenEncoders::make_tiny(1, torch::kCPU);
      const std::string enc_name = vitb16 ? "vitb16-random" : "tiny";
      gp::train::SyntheticSource src(per_task, length, 224);
      const auto dir = fs::temp_directory_path() / ("gp_bench_train_" + std::to_string(::getpid()));
      fs::remove_all(dir);
      gp::train::TrainOptions o;
      o.cache_dir = dir / "cache";
      o.epochs = 1;
      o.batch_size = vitb16 ? 8 : demo_opts.batch_size;
      o.lr = 1e-3;
      o.warmup_steps = 5;
      o.predictor =
          vitb16 ? gp::model::PredictorConfig{} : gp::app::demo_predictor_config(demo_opts.head_width);
      o.encoder_json = {{"kind", enc_name}};
      // Cache fill (first run), then epochs with a warm cache vs recomputing every window.
      o.out = dir / "fill";
      auto fill = gp::train::train_predictor(src, enc, o);
      std::vector<double> cached, recomputed;
      const int reps = vitb16 ? 1 : 3;
      for (int rep = 0; rep < reps; ++rep) {
        o.out = dir / ("cached" + std::to_string(rep));
        o.recompute_features = false;
        auto t0 = Clock::now();
        gp::train::train_predictor(src, enc, o);
        cached.push_back(seconds_since(t0));
        o.out = dir / ("recomputed" + std::to_string(rep));
        o.recompute_features = true;
        t0 = Clock::now();
        gp::train::train_predictor(src, enc, o);
        recomputed.push_back(seconds_since(t0));
      }
      std::sort(cached.begin(), cached.end());
      std::sort(recomputed.begin(), recomputed.end());
      const auto mid = cached.size() / 2;
      const nlohmann::json extra = {{"episodes", src.episodes().size()},
                                    {"steps_per_epoch", fill.steps},
                                    {"cache_fill_s", fill.feature_seconds},
                                    {"encoder", enc_name}};
      r.record("train.epoch.cached_features", "s", cached, extra);
      r.record("train.epoch.recomputed_features", "s", recomputed,
               {{"speedup_cached_vs_recomputed", recomputed[mid] / cached[mid]}, {"encoder", enc_name}});
      if (vitb16) {
        fs::remove_all(dir);
        return;
      }

      // Evaluation: every frame of one episode, features from the (warm) cache.
      fs::create_directories(dir / "evalrun");
      auto eval_cfg = o.predictor;
      eval_cfg.vision_width = static_cast<int>(tiny.vision.hidden_size);
      eval_cfg.text_width = static_cast<int>(tiny.text.hidden_size);
      gp::model::GazePredictor head(eval_cfg);
      head->eval();
      gp::model::PredictorRun run{dir, {}, head->config(), std::move(enc), head, 16.0};
      gp::train::FeatureCache cache(o.cache_dir, run.encoders, src);
      const auto& ep = src.episodes().front();
      std::vector<std::int64_t> all;
      for (std::int64_t f = 0; f < ep.length; ++f) all.push_back(f);
      cache.ensure(ep.episode_index, all);
      const double ns = r.time_ns(
          "train.eval.episode",
          [&] { gp::train::predict_episode(run, cache, src, ep.episode_index, ep.instruction); },
          {{"frames", ep.length}}, 5);
      r.record("train.eval.frames_per_s", "frames/s", {ep.length / (ns * 1e-9)}, {{"head", "demo"}});
      fs::remove_all(dir);
    });

}  // namespace
