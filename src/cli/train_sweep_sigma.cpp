// `gazeprompt sweep-sigma`: one predictor run per Gaussian-target sigma and a tab:sigma-shaped table.
#include <cstdio>
#include <memory>
#include <sstream>

#include "cli/command.h"
#include "core/error.h"
#include "train/sweep.h"

namespace {

struct Options {
  std::string dataset, out, sigmas = "4,8,16,24";
  gp::train::EncoderChoice encoder;
  gp::train::TrainOptions train;
};

int run_sweep(const Options& o) {
  std::vector<double> sigmas;
  std::stringstream ss(o.sigmas);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t used = 0;
      sigmas.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw gp::UserError("--sigmas: '" + item + "' is not a number");
    }
  }
  auto sweep = gp::train::sweep_sigma(o.dataset, o.out, sigmas, o.encoder, o.train);
  std::fputs(gp::train::sigma_table_markdown(sweep).c_str(), stdout);
  return 0;
}

const bool registered = gp::cli::register_command(
    "sweep-sigma", "Train and evaluate one predictor per target sigma (paper tab:sigma)", [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--dataset", o->dataset, "LeRobot dataset directory")->required();
      app.add_option("--out", o->out, "output directory (runs + sigma_sweep.json/.md)")->required();
      app.add_option("--sigmas", o->sigmas, "comma-separated sigmas in grid cells")->capture_default_str();
      app.add_option("--clip", o->encoder.clip_dir, "CLIP ViT-B/16 snapshot directory");
      app.add_option("--encoder", o->encoder.encoder, "'tiny' (default without --clip)");
      app.add_flag("--bf16-features", o->encoder.bf16,
                   "compute the frozen features in bf16 (FastClipVision; where the CPU has AMX-BF16 / "
                   "AVX512-BF16, or on CUDA): faster, but it degraded the tiny-encoder demo predictor "
                   "(docs/performance.md)");
      app.add_option("--seed", o->train.seed, "seed")->capture_default_str();
      app.add_option("--epochs", o->train.epochs, "maximum epochs")->capture_default_str();
      app.add_option("--lr", o->train.lr, "peak learning rate")->capture_default_str();
      app.add_option("--warmup", o->train.warmup_steps, "warm-up steps")->capture_default_str();
      app.add_option("--batch", o->train.batch_size, "batch size")->capture_default_str();
      app.add_flag("--progress", o->train.progress, "progress bar even without a TTY");
      return [o] { return run_sweep(*o); };
    });

}  // namespace
