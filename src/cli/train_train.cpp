// `gazeprompt train`: train the gaze predictor head on a LeRobot dataset with gaze.
#include <cstdio>
#include <memory>

#include "cli/command.h"
#include "model/device.h"
#include "train/encoder_choice.h"
#include "train/evaluate.h"
#include "train/trainer.h"

namespace {

struct Options {
  std::string dataset, out, cache;
  gp::train::EncoderChoice encoder;
  gp::train::TrainOptions train;
  std::string camera;
};

int run_train(Options& o) {
  auto source = gp::train::open_lerobot_gaze(o.dataset, o.camera);
  std::unique_ptr<gp::model::FrozenEncoders> enc;
  o.train.out = o.out;
  o.train.dataset = std::filesystem::absolute(o.dataset).string();
  o.train.cache_dir = o.cache.empty() ? std::filesystem::path(o.out).parent_path() / "feature-cache"
                                      : std::filesystem::path(o.cache);
  o.train.encoder_json = gp::train::prepare_encoders(o.encoder, o.out, gp::model::default_device(), enc);
  auto r = gp::train::train_predictor(*source, *enc, o.train);
  enc.reset();
  auto run = gp::model::load_predictor_run(o.out, gp::model::default_device());
  const auto readout = gp::train::select_readout(run, *source, o.train.cache_dir);
  std::printf(
      "trained %d epochs (%s), best epoch %d, val loss %.4f, %.1f s (features %.1f s: %lld computed, %lld "
      "from cache)\n",
      r.epochs_done, r.early_stopped ? "early stop" : "epoch limit", r.best_epoch + 1, r.best_val_loss,
      r.seconds, r.feature_seconds, static_cast<long long>(r.frames_computed),
      static_cast<long long>(r.frames_loaded));
  std::printf("readout: EMA alpha %.1f (lowest validation L2 of the grid)\n",
              readout["ema_alpha"].get<double>());
  std::printf("run: %s\n", o.out.c_str());
  return 0;
}

const bool registered = gp::cli::register_command(
    "train",
    "Train the gaze predictor on a LeRobot dataset with observation.gaze, then choose its readout EMA alpha "
    "on "
    "the validation episodes",
    [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--dataset", o->dataset, "LeRobot dataset directory")->required();
      app.add_option("--out", o->out, "run directory to write")->required();
      app.add_option("--clip", o->encoder.clip_dir, "CLIP ViT-B/16 snapshot directory (real weights)");
      app.add_option("--encoder", o->encoder.encoder, "'tiny': seeded random small CLIP, saved into the run");
      app.add_flag("--bf16-features", o->encoder.bf16,
                   "compute the frozen features in bf16 (FastClipVision; where the CPU has AMX-BF16 / "
                   "AVX512-BF16, or on CUDA): faster, but it degraded the tiny-encoder demo predictor "
                   "(docs/performance.md)");
      app.add_option("--cache", o->cache, "feature cache root (default: <out>/../feature-cache)");
      app.add_option("--camera", o->camera, "head camera key (default: the cam_high/head camera)");
      app.add_option("--sigma", o->train.sigma, "Gaussian target sigma in 224-grid cells")
          ->capture_default_str();
      app.add_option("--seed", o->train.seed, "seed for split, sampling and init")->capture_default_str();
      app.add_option("--epochs", o->train.epochs, "maximum epochs")->capture_default_str();
      app.add_option("--patience", o->train.patience, "early-stopping patience (epochs)")
          ->capture_default_str();
      app.add_option("--batch", o->train.batch_size, "batch size")->capture_default_str();
      app.add_option("--lr", o->train.lr, "peak learning rate")->capture_default_str();
      app.add_option("--warmup", o->train.warmup_steps, "warm-up steps")->capture_default_str();
      app.add_option("--val-fraction", o->train.val_fraction,
                     "episodes per task for validation (best epoch, readout EMA alpha)")
          ->check(CLI::Range(0.0, 0.9))
          ->capture_default_str();
      app.add_option("--test-fraction", o->train.test_fraction,
                     "episodes per task held out as a test split that training and selection never read "
                     "(eval --split test)")
          ->check(CLI::Range(0.0, 0.9))
          ->capture_default_str();
      app.add_option("--instruction-contrast", o->train.instruction_contrast,
                     "weight of the counterfactual-instruction term for tasks with several instructions (0: "
                     "off, the paper's loss)")
          ->check(CLI::NonNegativeNumber)
          ->capture_default_str();
      app.add_flag("--resume", o->train.resume, "continue from RUN/checkpoint");
      app.add_flag("--progress", o->train.progress, "show the progress bar even when stderr is not a TTY");
      return [o] { return run_train(*o); };
    });

}  // namespace
