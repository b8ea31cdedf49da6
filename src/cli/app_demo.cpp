// `gazeprompt demo`: the README's main command (see app/demo.h for what it does and checks).
#include <memory>
#include <string>

#include "app/demo.h"
#include "cli/command.h"
#include "io/video.h"

namespace {

const bool registered = gp::cli::register_command(
    "demo", "Synthetic suite -> train the gaze predictor -> evaluate -> checks (PASS/FAIL)",
    [](CLI::App& app) {
      auto o = std::make_shared<gp::app::DemoOptions>();
      auto codec = std::make_shared<std::string>("h264");
      app.add_option("--out", o->out, "output directory")->capture_default_str();
      app.add_option("--clip", o->clip_dir,
                     "CLIP ViT-B/16 snapshot directory (default: tiny random encoder)");
      app.add_option("--episodes-per-task", o->episodes_per_task, "synthetic episodes per task")
          ->capture_default_str();
      app.add_option("--seed", o->seed, "seed of the suite and the training")->capture_default_str();
      app.add_option("--epochs", o->epochs, "maximum training epochs (tiny encoder)")->capture_default_str();
      app.add_option("--lr", o->lr, "peak learning rate (tiny encoder)")->capture_default_str();
      app.add_option("--patience", o->patience, "early-stopping patience in epochs (tiny encoder)")
          ->capture_default_str();
      app.add_option("--batch", o->batch_size, "batch size (tiny encoder)")->capture_default_str();
      app.add_option("--head-width", o->head_width,
                     "fusion width of the demo head, a multiple of 32 (tiny encoder)")
          ->capture_default_str();
      app.add_option("--instruction-contrast", o->instruction_contrast,
                     "weight of the counterfactual-instruction term (train --instruction-contrast; 0: the "
                     "paper's loss alone)")
          ->check(CLI::NonNegativeNumber)
          ->capture_default_str();
      app.add_flag("--progress", o->progress, "progress bar even without a TTY");
      app.add_flag("--bf16-features", o->bf16_features,
                   "compute the frozen features in bf16 (FastClipVision; where the CPU has AMX-BF16 / "
                   "AVX512-BF16, or on CUDA): faster, but it degraded the tiny-encoder demo predictor "
                   "(docs/performance.md)");
      app.add_option("--fps", o->fps, "frame rate of the synthetic suite (when it is generated)")
          ->check(CLI::Range(1, 120))
          ->capture_default_str();
      app.add_option("--codec", *codec,
                     "video codec of the synthetic suite: h264 (fast to write) or av1 (LeRobot's default)")
          ->capture_default_str();
      app.add_flag("--eval-only", o->eval_only,
                   "evaluate and check the run already in OUT/run (no training)");
      return [o, codec] {
        o->codec = gp::io::parse_video_codec(*codec);
        return gp::app::run_demo(*o).value("pass", false) ? 0 : 2;
      };
    });

}  // namespace
