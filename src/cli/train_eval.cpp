// `gazeprompt eval`: evaluate a trained predictor on its run's validation (or test) episodes.
#include <cstdio>
#include <memory>

#include "cli/command.h"
#include "model/device.h"
#include "train/encoder_choice.h"
#include "train/evaluate.h"

namespace {

struct Options {
  std::string dataset, predictor, json, cache, camera, per_frame;
  std::string split = "val";
  double ema_alpha = 0.0;
  bool no_samples = false;
};

int run_eval(const Options& o) {
  auto source = gp::train::open_lerobot_gaze(o.dataset, o.camera);
  auto run = gp::model::load_predictor_run(o.predictor, gp::model::default_device());
  gp::train::EvalOptions eo;
  eo.cache_dir = o.cache.empty() ? std::filesystem::path(o.predictor).parent_path() / "feature-cache"
                                 : std::filesystem::path(o.cache);
  eo.out_json = o.json;
  eo.per_frame_csv = o.per_frame;
  eo.write_samples = !o.no_samples;
  eo.split = o.split;
  eo.ema_alpha = o.ema_alpha;
  eo.dataset = std::filesystem::absolute(o.dataset).string();
  auto r = gp::train::evaluate_predictor(run, *source, eo);
  std::printf("%-24s %8s %10s %10s %10s %10s\n", "task", "frames", "L2@2160", "raw@2160", "centre",
              "mean-gaze");
  auto row = [](const std::string& name, const nlohmann::json& t) {
    std::printf("%-24s %8lld %10.1f %10.1f %10.1f %10.1f\n", name.substr(0, 24).c_str(),
                static_cast<long long>(t["n_frames"].get<std::int64_t>()), t["l2_2160"].get<double>(),
                t["l2_2160_raw"].get<double>(), t["baseline_center_l2_2160"].get<double>(),
                t["baseline_mean_l2_2160"].get<double>());
  };
  std::printf("%s episodes, EMA alpha %.2f\n", o.split.c_str(), r["ema_alpha"].get<double>());
  for (const auto& [task, t] : r["tasks"].items()) row(task, t);
  row("mean", r["mean"]);
  return 0;
}

const bool registered = gp::cli::register_command(
    "eval", "Evaluate a gaze predictor run on its validation or test episodes (pixel-L2 vs baselines)",
    [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--dataset", o->dataset, "LeRobot dataset directory (the one the run was trained on)")
          ->required();
      app.add_option("--predictor", o->predictor, "run directory written by `gazeprompt train`")->required();
      app.add_option("--json", o->json, "where to write eval.json (default RUN/eval.json)");
      app.add_option("--cache", o->cache, "feature cache root (default: <run>/../feature-cache)");
      app.add_option("--camera", o->camera, "head camera key");
      app.add_flag("--no-samples", o->no_samples, "skip RUN/eval_samples");
      app.add_option("--split", o->split,
                     "val: the validation episodes (also used for selection); test: the held-out ones "
                     "(train --test-fraction)")
          ->check(CLI::IsMember({"val", "test"}))
          ->capture_default_str();
      app.add_option("--ema-alpha", o->ema_alpha,
                     "causal EMA alpha of the readout (0: the run's readout.ema_alpha)")
          ->check(CLI::Range(0.0, 1.0))
          ->capture_default_str();
      app.add_option("--per-frame", o->per_frame,
                     "also write one CSV row per frame "
                     "(episode,task,frame,gaze_x,gaze_y,pred_x,pred_y,raw_x,raw_y,err_px,"
                     "confidence)");
      return [o] { return run_eval(*o); };
    });

}  // namespace
