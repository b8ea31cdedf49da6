// `gazeprompt demo`: the README's main command (see train/demo.h for what it does and checks).
#include <cstdio>
#include <memory>

#include "cli/command.h"
#include "core/error.h"
#include "train/demo.h"

#if __has_include("sim/suite.h")
#include "sim/suite.h"
#define GP_DEMO_HAVE_SIM 1
#endif

namespace {

int run_demo_cmd(const gp::train::DemoOptions& o) {
  gp::train::SuiteMaker maker = [](const std::filesystem::path& dataset, int per_task, std::uint64_t seed) {
#ifdef GP_DEMO_HAVE_SIM
    gp::sim::SuiteOptions so;
    so.out = dataset;
    so.episodes_per_task = per_task;
    so.seed = seed;
    gp::sim::write_suite(so, [](const std::string& msg) { std::fprintf(stderr, "sim: %s\n", msg.c_str()); });
#else
    (void)per_task;
    (void)seed;
    throw gp::UserError("this build has no sim module: cannot generate " + dataset.string());
#endif
  };
  auto summary = gp::train::run_demo(o, maker);
  return summary.value("pass", false) ? 0 : 2;
}

const bool registered = gp::cli::register_command(
    "demo", "Synthetic suite -> train the gaze predictor -> evaluate -> checks (PASS/FAIL)", [](CLI::App& app) {
      auto o = std::make_shared<gp::train::DemoOptions>();
      app.add_option("--out", o->out, "output directory")->capture_default_str();
      app.add_option("--clip", o->clip_dir, "CLIP ViT-B/16 snapshot directory (default: tiny random encoder)");
      app.add_option("--episodes-per-task", o->episodes_per_task, "synthetic episodes per task")->capture_default_str();
      app.add_option("--seed", o->seed, "seed of the suite and the training")->capture_default_str();
      app.add_option("--epochs", o->epochs, "maximum training epochs (tiny encoder)")->capture_default_str();
      app.add_option("--lr", o->lr, "peak learning rate (tiny encoder)")->capture_default_str();
      app.add_flag("--progress", o->progress, "progress bar even without a TTY");
      return [o] { return run_demo_cmd(*o); };
    });

}  // namespace
