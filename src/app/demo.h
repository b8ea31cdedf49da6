#pragma once
// `gazeprompt demo`: synthetic suite -> predictor training (tiny random CLIP unless a real one
// is given) -> evaluation -> the instruction-swap check -> summary.json + summary.txt.
//
// OUT/dataset      the synthetic LeRobot suite (sim::write_suite at fps / codec; reused if present)
// OUT/run          the predictor run (run.json, model.pt, metrics.jsonl, eval.json, eval_samples/)
// OUT/feature-cache
// OUT/summary.json {"seed", "split": "test", "test_episodes": [...], "ema_alpha", "readout" (run.json's),
//                   "tasks": {"t1": {"l2_2160", "baseline_center_l2_2160", "baseline_mean_l2_2160",
//                   "threshold_l2_2160", "ratio" (l2 / threshold; < 1 passes), "n_frames"}, ...},
//                   "t1_swap_rate": r, "t1_swap_frames": n, "t1_swap_episodes": [{"episode",
//                   "instruction", "hits": one 0/1 per frame}], "checks": [{"name","pass","detail"}],
//                   "pass": bool, "seconds": s, "stage_seconds": {"suite", "features", "training",
//                   "readout_selection", "evaluation", "precision_check"} (suite: generation or the
//                   check that it exists; features and training only when this call trained)}
// OUT/summary.txt  the same, readable, with PASS/FAIL per check (also printed)
// OUT/report.html  the HTML report of the run and the dataset
//
// Split: per task, val_fraction of the episodes select the best epoch and the readout's EMA
// alpha (train::select_readout), test_fraction are held out and everything below is scored on
// them only; the rest train. The suite's seed is --seed (the split and the initialisation use it
// too), so other seeds give suites no tuning run has seen.
//
// Checks (test episodes, EMA readout): (1) on every task the predictor's L2 is below half
// of the better of the two baselines; (2) on t1, with the instruction swapped ("red" <->
// "yellow") on the same frames, the predicted gaze lies nearest to a bowl of the swapped colour
// on >= 80% of the frames before the episode's first grasp (bowl positions: sim_truth
// placements_px; first grasp: the earliest "grasp" event). Measured beside the checks, not one
// of them: where the CPU has fast bf16, how often the bf16 streaming predictor agrees with the
// float32 one (raw soft-argmax within 1 px of the 224 grid) over the first
// precision_episodes_per_task test episodes of every task (compare_precisions;
// summary.json "bf16_agreement": {"frames", "within_1px", "fraction", "max_px", "kernels",
// "target": 0.99, "met"}, null when not measured).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

// GCC 12 reports a false -Wnull-dereference inside nlohmann-json's basic_json::value() once it
// is inlined here (json.hpp's `return m_type;`); it fails -DGP_WERROR=ON builds. Diagnostic
// pragmas act by source location, so ignoring it around this first inclusion silences only
// nlohmann-json's own lines.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <nlohmann/json.hpp>
#pragma GCC diagnostic pop

#include "io/video.h"
#include "model/predictor.h"

namespace gp::train {
struct TrainOptions;
class GazeDataSource;
}  // namespace gp::train

namespace gp::app {

struct DemoOptions {
  std::filesystem::path out = "gazeprompt-demo";
  std::string clip_dir;  // empty: tiny random encoder
  int episodes_per_task = 48;
  double val_fraction = 1.0 / 6.0;   // per task: 8 of 48 episodes select the epoch and the readout
  double test_fraction = 1.0 / 6.0;  // ... 8 are held out for the checks; 32 train
  std::uint64_t seed = 0;
  int epochs = 8;
  int patience = 4;
  double lr = 2e-3;
  int warmup_steps = 20;
  int batch_size = 16;
  int head_width = 64;                // fusion width of the tiny demo head (see demo_predictor_config)
  double instruction_contrast = 2.0;  // TrainOptions::instruction_contrast (tiny and --clip)
  bool progress = false;
  bool eval_only = false;                        // evaluate and check OUT/run as it is (no training)
  int fps = 15;                                  // of the synthetic suite, when it is generated
  io::VideoCodec codec = io::VideoCodec::kH264;  // ... (h264: fast to write)
  bool bf16_features = false;                    // frozen features in bf16 (train --bf16-features)
  int precision_episodes_per_task = 1;           // bf16-vs-fp32 streaming check (0: none)
};

// bf16 against float32 streaming on one run (the demo's bf16_agreement): frames
// compared, how many had the raw soft-argmax within 1 px of the 224 grid, the largest gap.
// frames == 0 when the CPU has no fast bf16 (nothing is compared, no check is made).
struct PrecisionAgreement {
  std::int64_t frames = 0;
  std::int64_t within_1px = 0;
  double max_px = 0.0;
  std::string kernels;
  double fraction() const {
    return frames ? static_cast<double>(within_1px) / static_cast<double>(frames) : 0.0;
  }
};
PrecisionAgreement compare_precisions(const std::filesystem::path& run_dir,
                                      const train::GazeDataSource& source, int per_task,
                                      const std::string& split = "test");

// The predictor head the tiny demo trains (the paper's widths are used with --clip): fusion
// width W, FFNs 2W, upsampler W/2-W/4-W/4-W/8 (the paper's structure: 4 heads, 2 fusion
// layers, 224x224 logits), small enough to train on 2 CPU cores. W must be a multiple of 32.
model::PredictorConfig demo_predictor_config(int width = 32);

// Sets the tiny demo head's training in `to`: demo_predictor_config(o.head_width), o's epochs,
// patience, learning rate, warm-up and batch size, and the instruction-contrast weight. The
// demo (tiny encoder) and the benchmark's predictor stage both train this way.
void apply_demo_training(train::TrainOptions& to, const DemoOptions& o);

// Returns the summary JSON; "pass" says whether every check passed. Also writes OUT/report.html
// (analysis/report.h: the run's evaluation and the dataset's anticipation leads).
nlohmann::json run_demo(const DemoOptions& options);

struct SwapResult {
  double rate = 0.0;        // fraction of the frames on a bowl of the swapped colour
  std::int64_t frames = 0;  // frames before the first grasp, over the split's t1 episodes
  nlohmann::json episodes = nlohmann::json::array();  // [{"episode","instruction","hits": "0110..."}]
};

// The t1 instruction-swap check of a run on the t1 episodes of one part of its split.
SwapResult t1_swap_rate(const std::filesystem::path& run_dir, const std::filesystem::path& dataset,
                        const std::filesystem::path& cache_dir, const std::string& split = "test");

}  // namespace gp::app
