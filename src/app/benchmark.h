#pragma once
// `gazeprompt benchmark`: the closed-loop benchmark (docs/benchmark.md). Everything from
// nothing: the training suite (the scripted expert in the world), the gaze predictor, the
// prompted exports, one visuomotor policy per method, and rollouts of every condition on
// held-out evaluation seeds through the real openpi protocol (rollout client -> [gazeprompt
// serve proxy] -> policy server, all in this process on loopback ports), then the statistics
// (results.json) and the report.
//
// Conditions (method column of the rollouts):
//   vanilla            policy trained on unmodified images, served directly
//   gaze-prompt        policy trained on `export --cue gaze`, served through the proxy with
//                      --cue gaze and the predictor trained on the same suite
//   aux-loss           policy trained on unmodified images + KL of its language-to-vision
//                      attention toward the recorded gaze, served directly
//   oracle-gaze        the gaze-prompt policy with the simulated operator's own gaze drawn by the
//                      rollout client (RolloutOptions::oracle_gaze)
//   no-crosshair       the gaze-prompt policy through the proxy with --cue none
// full scale adds per-task policies (t1 and t6; `per_task` adds others), the t6 cue sources (kalman-future,
// current, random, none: trained on that export, served with that cue), the t1 instruction swap and the
// unified six-task table.
//
// Stages write into OUT/<stage>/ and finish by writing OUT/<stage>/stage.json {"key": ...}; a
// stage whose stage.json holds the key of its configuration and inputs is skipped, so an
// interrupted benchmark resumes and a changed option reruns only what depends on it. Rollout
// stages resume episode by episode (rollouts.csv).
// Seeds: the suite uses `train_seed` (< 2^31); every condition is evaluated on the same
// episodes of `eval_seed` (>= 2^31).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace gp::app {

struct BenchmarkOptions {
  std::filesystem::path out = "gazeprompt-benchmark";
  std::string scale = "quick";  // tiny (tests) | quick | full
  int episodes_per_task = 0;    // training suite; 0: the scale's default
  int rollouts = 0;             // per task and condition; 0: the scale's default
  int policy_epochs = 0;        // 0: the scale's default
  int predictor_epochs = 0;     // 0: the scale's default
  // Multi-task policy training on every K-th frame of each episode
  // (policy::PolicyTrainOptions::frame_stride); 0: the scale's default. Single-task policies
  // (full scale's per-task t1 and t6, the cue sources) train on every frame.
  int policy_frame_stride = 0;
  // Random-shift augmentation of the policies' training images, px per axis
  // (policy::PolicyTrainOptions::augment_shift); -1: the scale's default.
  int policy_augment_shift = -1;
  double aux_gaze_weight = 0.5;  // the aux-loss method's KL weight
  // The tasks with per-task policies (every method) at full scale: "all" or a list "t1,t4,t6"
  // that includes t1 and t6 (the swap and cue-ablation tables use their policies); empty: t1,t6.
  // Other scales have none, and a non-empty value there throws gp::UserError. The stage names
  // and keys of a task do not depend on which other tasks are listed.
  std::string per_task;
  std::uint64_t train_seed = 0;
  std::uint64_t eval_seed = (1ull << 31) + 7;
  // A new chunk every `replan` steps, the executed action ACT's temporal ensemble of the chunks
  // covering the step with weight `ensemble` (closedloop RolloutOptions::ensemble; unset: the
  // newest chunk alone). Chosen on development seeds (docs/benchmark.md, "Temporal ensembling").
  int replan = 1;
  std::optional<double> ensemble = 0.01;
  // Rollouts send every frame (closedloop RolloutOptions::stream): the proxy's gaze predictor
  // then sees consecutive frames, as in training; the executed actions are unchanged.
  bool stream = true;
  // Concurrent rollout clients per rollout stage (each its own connection through the proxy to
  // the policy server). A stage's episodes are split into 4 x workers contiguous shards (the
  // count is fixed in the stage folder at its first run, so a resume with another worker count
  // keeps the split), each written to OUT/<stage>/shard-K/ and merged into OUT/<stage>/ in shard
  // order, which is the order one client writes them. Episodes keep their seeds, so the results
  // do not depend on the count (up to the floating-point reduction order of the servers' threads).
  int rollout_workers = 2;
  // Only the rollout stages whose names contain one of these strings (e.g. "unified-vanilla"),
  // and the stages they are built from; empty: everything. The statistics then cover every
  // condition whose rollout stage in `out` is complete for the current configuration (run now,
  // before, or copied in from another machine's run: a stage's key depends on its configuration
  // only), and results.json lists the others under "missing_conditions". The attention stage
  // runs when all three unified policies are selected. A string that matches no stage throws
  // gp::UserError listing the stage names.
  std::vector<std::string> only;
  bool progress = false;
  std::function<void(const std::string&)> log;  // a line per stage (elapsed, ETA)
};

// Runs (or resumes) the benchmark; returns results.json's content.
nlohmann::json run_benchmark(const BenchmarkOptions& options);

}  // namespace gp::app
