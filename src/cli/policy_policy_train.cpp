// `gazeprompt policy-train`: behaviour cloning of the closed-loop benchmark's policy
// (policy/policy_train.h, docs/policy.md).
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli/command.h"
#include "core/error.h"
#include "policy/policy_train.h"

namespace {

struct Options {
  gp::policy::PolicyTrainOptions train;
  std::vector<std::string> tasks;
  std::vector<std::string> datasets;
  std::string film = "both";
  bool no_film = false;
  bool no_progress = false;
};

int run(Options& o) {
  o.train.tasks = o.tasks;
  o.train.config.film = o.no_film ? gp::policy::PolicyConfig::Film::none : gp::policy::film_from_name(o.film);
  o.train.dataset = o.datasets.front();
  o.train.extra_datasets.assign(o.datasets.begin() + 1, o.datasets.end());
  o.train.progress = !o.no_progress && (o.train.progress || ::isatty(2));
  o.train.log = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
  const auto r = gp::policy::train_policy(o.train);
  std::printf(
      "policy-train: %s: %d epochs (best %d, val l1 %.4f), %lld steps, %lld parameters, %.0f s "
      "(decode %.0f s, %.1f ms/step)\n",
      o.train.out.c_str(), r.epochs_done, r.best_epoch + 1, r.best_val_l1, static_cast<long long>(r.steps),
      static_cast<long long>(r.parameters), r.seconds, r.load_seconds, r.step_ms);
  return 0;
}

const bool registered = gp::cli::register_command(
    "policy-train",
    "train the closed-loop benchmark's visuomotor policy on a LeRobot dataset (behaviour cloning)",
    [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      auto& t = o->train;
      app.add_option(
             "--dataset", o->datasets,
             "LeRobot dataset (v3.0 or v2.1; a sim suite or an export of one); several: trained on as one "
             "(same camera sizes and fps)")
          ->required();
      app.add_option("--out", t.out, "run directory to write")->required();
      app.add_option("--tasks", o->tasks, "train on these tasks only (t1 ... t6; default: all)");
      app.add_option(
             "--aux-gaze-weight", t.aux_gaze_weight,
             "weight of the KL term pulling the language-to-vision attention toward the recorded gaze "
             "(the aux-loss method; 0: off)")
          ->capture_default_str();
      app.add_option("--clip", t.clip_dir, "CLIP snapshot for the text tower (default: the tiny random one)");
      app.add_option("--epochs", t.epochs, "epochs")->capture_default_str();
      app.add_option("--batch", t.batch_size, "batch size")->capture_default_str();
      app.add_option("--lr", t.lr, "peak learning rate")->capture_default_str();
      app.add_option("--warmup", t.warmup_steps, "warm-up steps")->capture_default_str();
      app.add_option("--horizon", t.config.horizon, "action chunk length")->capture_default_str();
      app.add_option("--dim", t.config.dim, "token width of the head encoder")->capture_default_str();
      app.add_option("--keypoints", t.config.keypoints,
                     "spatial-softmax keypoints read out of the head view (0: none)")
          ->check(CLI::Range(0, 256))
          ->capture_default_str();
      app.add_option("--wrist-keypoints", t.config.wrist_keypoints,
                     "spatial-softmax keypoints read out of each wrist view (0: none)")
          ->check(CLI::Range(0, 256))
          ->capture_default_str();
      auto* film =
          app.add_option("--film", o->film,
                         "condition the head view's features on the instruction (FiLM, docs/policy.md): both "
                         "(the first conv's map and the token map), tokens (the token map only) or none")
              ->check(CLI::IsMember({"none", "both", "tokens"}))
              ->capture_default_str();
      app.add_flag("--no-film", o->no_film, "same as --film none: the network before FiLM")->excludes(film);
      app.add_option("--augment-shift", t.augment_shift,
                     "random-shift augmentation of training images, px per axis (0: off)")
          ->check(CLI::Range(0, 32))
          ->capture_default_str();
      app.add_option("--frame-stride", t.frame_stride,
                     "train on every K-th frame of each episode (with its full action chunk); only those "
                     "frames' images are held in memory")
          ->check(CLI::Range(1, 64))
          ->capture_default_str();
      app.add_option("--seed", t.seed, "seed for split, sampling and init")->capture_default_str();
      app.add_option("--val-fraction", t.val_fraction, "episodes per task held out for validation")
          ->capture_default_str();
      app.add_option("--threads", t.threads, "torch threads (0: torch's default)")->capture_default_str();
      app.add_flag("--resume", t.resume, "continue from RUN/checkpoint");
      app.add_flag("--progress", t.progress, "progress bar even when stderr is not a terminal");
      app.add_flag("--no-progress", o->no_progress, "no progress bar");
      return [o] { return run(*o); };
    });

}  // namespace
