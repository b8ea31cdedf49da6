#pragma once
// Evaluation of a trained predictor the way the paper reports it (app:sigma): every frame of the
// episodes of one part of the run's split (validation by default; "test" for held-out claims) in
// order, a rolling N-frame window (the first frames repeat frame 0), the 3x3 soft-argmax readout
// of softmax(logits) (core/heatmap.h) and a causal EMA (the run's readout alpha,
// model/readout.h, unless EvalOptions::ema_alpha overrides it; reset per episode). Pixel-L2 per task and
// mean, in 2160-px head-crop units (error in stored pixels x 2160 / stored width) and at 224, with ("l2_*")
// and without ("l2_*_raw") EMA, next to two baselines on the same frames: the image centre and the mean gaze
// over the training split.
//
// eval.json:
//   {"tasks": {"t1": {"n_frames", "l2_2160", "l2_224", "l2_2160_raw", "l2_224_raw",
//                     "baseline_center_l2_2160", "baseline_mean_l2_2160"}, ...},
//    "mean": {same fields; n_frames summed, errors = unweighted mean over tasks},
//    "confidence_bins": [{"lo", "hi", "n_frames", "l2_2160", "l2_2160_raw"} x 10]: every frame
//      binned by its confidence (core/heatmap.h heatmap_confidence with the run's sigma, the
//      value serve reports) in [lo, hi) (the last bin includes 1), errors null for empty bins,
//    "episodes": [episode indices], "split": "val" | "test", "ema_alpha": a, "run": "...",
//    "dataset": "..."}
// eval_samples.json: [{"task","episode","frame_index","image","heatmap","gaze_true":[x,y],
//   "gaze_pred":[x,y]}] with gaze in stored pixels (EMA'd prediction); images are PNGs under
//   eval_samples/ (head frame as stored; heatmap grayscale 224x224, probability / max * 255).

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model/predictor_run.h"
#include "train/data.h"
#include "train/feature_cache.h"

namespace gp::train {

struct EpisodePrediction {
  std::vector<Vec2> raw;                     // soft-argmax readout, stored pixels
  std::vector<Vec2> ema;                     // after causal EMA, stored pixels
  std::vector<double> confidence;            // [0, 1] per frame, as the streaming runtime reports it
  std::vector<std::vector<float>> heatmaps;  // probabilities [224*224] for frames in keep_heatmaps
};

// Predicts every frame of one episode with `instruction` (not necessarily the episode's own).
EpisodePrediction predict_episode(model::PredictorRun& run, FeatureCache& cache, const GazeDataSource& source,
                                  std::int64_t episode_index, const std::string& instruction,
                                  const std::vector<std::int64_t>& keep_heatmaps = {},
                                  double ema_alpha = 0.0);  // 0: the run's readout alpha

struct EvalOptions {
  std::filesystem::path cache_dir;  // shared feature cache; empty: in memory
  std::filesystem::path out_json;   // default RUN/eval.json
  bool write_samples = true;        // RUN/eval_samples/ + RUN/eval_samples.json
  int sample_strip = 4;             // consecutive frames per task
  std::string dataset;              // recorded
  std::string split = "val";        // which part of the run's split: "val" or "test" (error if empty)
  double ema_alpha = 0.0;           // 0: the run's readout alpha
  // When set, one CSV row per evaluated frame, written atomically:
  // episode,task,frame,gaze_x,gaze_y,pred_x,pred_y,raw_x,raw_y,err_px,confidence (stored
  // pixels; err = EMA).
  std::filesystem::path per_frame_csv;
};

nlohmann::json evaluate_predictor(model::PredictorRun& run, const GazeDataSource& source,
                                  const EvalOptions& options);

// The readout's EMA alpha chosen on the run's validation episodes (model selection, as the best
// epoch is; the test episodes are not read): every validation frame predicted once, the causal
// EMA replayed at each alpha of kReadoutAlphaGrid, the alpha with the lowest pixel-L2 (unweighted
// mean over tasks, as eval.json "mean") kept (ties: the smaller alpha). Records
//   run.json "readout": {"ema_alpha", "selected_on": "val", "grid": [...],
//                        "val_l2_2160": [one per grid alpha], "val_frames"}
// atomically in run.dir and in run.run, and returns that object.
inline constexpr double kReadoutAlphaGrid[] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9};
nlohmann::json select_readout(model::PredictorRun& run, const GazeDataSource& source,
                              const std::filesystem::path& cache_dir);

}  // namespace gp::train
