// `gazeprompt benchmark`: the closed-loop benchmark, end to end (app/benchmark.h,
// docs/benchmark.md).
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>

#include "app/benchmark.h"
#include "cli/command.h"

namespace {

int run(gp::app::BenchmarkOptions& o, bool no_progress) {
  o.progress = !no_progress && (o.progress || ::isatty(2));
  o.log = [](const std::string& s) {
    std::fprintf(stderr, "%s\n", s.c_str());
    std::fflush(stderr);
  };
  const auto r = gp::app::run_benchmark(o);
  std::printf("gazeprompt benchmark: %s/results.json (%s scale, %.0f s)\n", o.out.c_str(), o.scale.c_str(),
              r.value("wall_s", 0.0));
  return 0;
}

const bool registered = gp::cli::register_command(
    "benchmark",
    "the closed-loop benchmark: suite -> predictor -> exports -> policies -> rollouts through serve -> stats "
    "-> report",
    [](CLI::App& app) {
      auto o = std::make_shared<gp::app::BenchmarkOptions>();
      auto no_progress = std::make_shared<bool>(false);
      app.add_option("--out", o->out, "output folder (a rerun resumes; finished stages are skipped)")
          ->capture_default_str();
      app.add_option(
             "--scale", o->scale,
             "quick (t1 and t6, unified policies, 20 rollouts per condition) | full (per-task t1/t6 "
             "policies, "
             "t6 cue sources, t1 instruction swap, unified six-task policies, 50 rollouts) | tiny (tests)")
          ->capture_default_str();
      app.add_option("--episodes-per-task", o->episodes_per_task, "training suite size (0: the scale's)")
          ->capture_default_str();
      app.add_option("--rollouts", o->rollouts, "rollouts per task and condition (0: the scale's)")
          ->capture_default_str();
      app.add_option("--policy-epochs", o->policy_epochs, "policy training epochs (0: the scale's)")
          ->capture_default_str();
      app.add_option("--predictor-epochs", o->predictor_epochs, "gaze predictor epochs (0: the scale's)")
          ->capture_default_str();
      app.add_option("--policy-frame-stride", o->policy_frame_stride,
                     "multi-task policies train on every K-th frame of each episode (0: the scale's; "
                     "single-task ones: every frame)")
          ->capture_default_str();
      app.add_option("--policy-augment-shift", o->policy_augment_shift,
                     "random-shift augmentation of the policies' training images, px (-1: the scale's)")
          ->check(CLI::Range(-1, 32))
          ->capture_default_str();
      app.add_option("--rollout-workers", o->rollout_workers,
                     "concurrent rollout clients per rollout stage (results do not depend on it)")
          ->check(CLI::Range(1, 64))
          ->capture_default_str();
      app.add_option("--only", o->only,
                     "run only the rollout stages whose names contain one of these (comma-separated, e.g. "
                     "unified-vanilla,unified-oracle-gaze) and what they need; results cover every finished "
                     "condition in --out")
          ->delimiter(',');
      app.add_option("--per-task", o->per_task,
                     "full scale: the tasks with per-task policies, 'all' or e.g. t1,t4,t6 (must include t1 "
                     "and t6; default t1,t6)");
      app.add_option("--aux-gaze-weight", o->aux_gaze_weight, "KL weight of the aux-loss method")
          ->capture_default_str();
      app.add_option("--train-seed", o->train_seed, "training suite seed (< 2^31)")->capture_default_str();
      app.add_option("--eval-seed", o->eval_seed, "evaluation seed of every condition (>= 2^31)")
          ->capture_default_str();
      app.add_option("--replan", o->replan, "actions executed from each chunk before asking again")
          ->capture_default_str();
      app.add_option_function<double>(
          "--ensemble", [o](double m) { o->ensemble = m; },
          "temporal-ensembling weight of the rollouts (rollout --ensemble; default 0.01)");
      app.add_flag_callback(
          "--no-ensemble", [o] { o->ensemble.reset(); },
          "execute the newest chunk alone (the rollouts before temporal ensembling: add --replan 5)");
      app.add_flag("--stream,!--no-stream", o->stream,
                   "rollouts send every frame (the proxy's predictor sees consecutive frames); default on");
      app.add_flag("--progress", o->progress, "progress bars even when stderr is not a terminal");
      app.add_flag("--no-progress", *no_progress, "no progress bars");
      return [o, no_progress] { return run(*o, *no_progress); };
    });

}  // namespace
