// `gazeprompt demo`: the README's main command (see train/demo.h for what it does and checks).
#include <cstdio>
#include <memory>

#include "cli/command.h"
#include "core/error.h"
#include "train/demo.h"

#if __has_include("analysis/report.h")
#include "analysis/report.h"
#define GP_DEMO_HAVE_REPORT 1
#ifdef GP_ANALYSIS_HAVE_IO
#include "analysis/anticipation_dataset.h"
#endif
#endif

#if __has_include("sim/suite.h")
#include "sim/suite.h"
#define GP_DEMO_HAVE_SIM 1
#endif

namespace {

int run_demo_cmd(const gp::train::DemoOptions& o, int fps, const std::string& codec_name) {
#ifdef GP_DEMO_HAVE_SIM
  const auto codec = gp::io::parse_video_codec(codec_name);
  gp::train::SuiteMaker maker = [fps, codec](const std::filesystem::path& dataset, int per_task, std::uint64_t seed) {
    gp::sim::SuiteOptions so;
    so.out = dataset;
    so.sim.fps = fps;
    so.codec = codec;
    so.episodes_per_task = per_task;
    so.seed = seed;
    gp::sim::write_suite(so, [](const std::string& msg) { std::fprintf(stderr, "sim: %s\n", msg.c_str()); });
  };
#else
  (void)fps;
  (void)codec_name;
  gp::train::SuiteMaker maker = [](const std::filesystem::path& dataset, int, std::uint64_t) {
    throw gp::UserError("this build has no sim module: cannot generate " + dataset.string());
  };
#endif
  auto summary = gp::train::run_demo(o, maker);
#ifdef GP_DEMO_HAVE_REPORT
  gp::analysis::ReportInputs in;
  in.run = o.out / "run";
  in.dataset_label = (o.out / "dataset").string();
  in.samples_per_task = 4;
#ifdef GP_ANALYSIS_HAVE_IO
  in.leads = gp::analysis::dataset_leads(o.out / "dataset", gp::analysis::DatasetLeadOptions{});
#endif
  if (in.leads.empty()) in.anticipation_note = "No anticipation events were measured on this dataset.";
  gp::analysis::write_text_file_atomic(o.out / "report.html", gp::analysis::render_report(in));
  std::printf("report: %s\n", (o.out / "report.html").c_str());
#endif
  return summary.value("pass", false) ? 0 : 2;
}

const bool registered = gp::cli::register_command(
    "demo", "Synthetic suite -> train the gaze predictor -> evaluate -> checks (PASS/FAIL)", [](CLI::App& app) {
      auto o = std::make_shared<gp::train::DemoOptions>();
      auto fps = std::make_shared<int>(15);
      auto codec = std::make_shared<std::string>("h264");
      app.add_option("--out", o->out, "output directory")->capture_default_str();
      app.add_option("--clip", o->clip_dir, "CLIP ViT-B/16 snapshot directory (default: tiny random encoder)");
      app.add_option("--episodes-per-task", o->episodes_per_task, "synthetic episodes per task")->capture_default_str();
      app.add_option("--seed", o->seed, "seed of the suite and the training")->capture_default_str();
      app.add_option("--epochs", o->epochs, "maximum training epochs (tiny encoder)")->capture_default_str();
      app.add_option("--lr", o->lr, "peak learning rate (tiny encoder)")->capture_default_str();
      app.add_option("--patience", o->patience, "early-stopping patience in epochs (tiny encoder)")->capture_default_str();
      app.add_option("--batch", o->batch_size, "batch size (tiny encoder)")->capture_default_str();
      app.add_option("--head-width", o->head_width, "fusion width of the demo head, a multiple of 32 (tiny encoder)")
          ->capture_default_str();
      app.add_option("--instruction-contrast", o->instruction_contrast,
                     "weight of the counterfactual-instruction term (train --instruction-contrast; 0: the paper's loss alone)")
          ->check(CLI::NonNegativeNumber)
          ->capture_default_str();
      app.add_flag("--progress", o->progress, "progress bar even without a TTY");
      app.add_option("--fps", *fps, "frame rate of the synthetic suite (when it is generated)")
          ->check(CLI::Range(1, 120))
          ->capture_default_str();
      app.add_option("--codec", *codec,
                     "video codec of the synthetic suite: h264 (fast to write) or av1 (LeRobot's default)")
          ->capture_default_str();
      app.add_flag("--eval-only", o->eval_only, "evaluate and check the run already in OUT/run (no training)");
      return [o, fps, codec] { return run_demo_cmd(*o, *fps, *codec); };
    });

}  // namespace
