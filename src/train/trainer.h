#pragma once
// Training the gaze predictor head on frozen, cached CLIP features (paper tab:impl).
//
// Loss: per-sample cross-entropy -sum(G* log softmax(logits)) over the output grid (224x224
// for the paper's head; PredictorConfig::output_size() in general) against
// gp::gaussian_target (core/heatmap.h) at the gaze scaled to the grid (x * 224 / width,
// y * 224 / height), sigma in grid cells; plus, when TrainOptions::instruction_contrast > 0,
// the counterfactual-instruction term described there. AdamW(0.9, 0.999), weight decay 0.01; lr: linear
// warm-up over `warmup_steps`, then cosine from `lr` to `min_lr` over the remaining steps of
// `epochs` epochs. An epoch draws as many task-balanced samples (with replacement) as there are
// training samples, in batches of `batch_size`. Validation loss: every validation sample once.
// Early stopping: stop after `patience` epochs without a lower validation loss; model.pt holds
// the best epoch's weights. bf16 autocast when the device is CUDA.
//
// Run directory (also see model/predictor_run.h): run.json, model.pt, metrics.jsonl
//   {"kind":"step","step","epoch","loss","lr"[,"contrast"]} per optimiser step ("loss" is the
//   cross-entropy; "contrast" the counterfactual-instruction term when it is on),
//   {"kind":"epoch","epoch","train_loss","val_loss","seconds"} per epoch,
// checkpoint/ (head.pt, optim.pt, state.json with epoch, step, best, patience counter, RNG
// state), replaced atomically at the end of every epoch. resume=true continues from it: the
// sampler is a pure function of (seed, epoch) and every other piece of state is in the
// checkpoint, so the result equals an uninterrupted run (on the same device and thread count).

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "model/predictor_run.h"
#include "train/data.h"

namespace gp::train {

struct TrainOptions {
  std::filesystem::path out;        // run directory
  std::filesystem::path cache_dir;  // feature cache root; empty: in memory only
  bool recompute_features = false;  // bypass the cache: encode every window every time (benchmarks)
  double sigma = 16.0;
  std::uint64_t seed = 0;
  int epochs = 100;
  int patience = 10;
  int batch_size = 64;
  double lr = 1e-4;
  double min_lr = 1e-6;
  int warmup_steps = 200;
  double weight_decay = 0.01;
  double val_fraction = 0.2;
  double test_fraction = 0.0;  // episodes per task in the split's test part (never trained or selected on)
  // Weight of the counterfactual-instruction term (0: the paper's loss alone). For a training
  // sample whose task has several instructions in the training split, the head is also run on
  // the same frames with another of them; the term -log(1 - q) penalises that prediction's
  // probability mass q on the operator's actual gaze (q: the prediction's expected value of the
  // target rescaled to a peak of 1). With more than two instructions the other one cycles with
  // the step. Validation loss and early stopping use the cross-entropy alone.
  double instruction_contrast = 0.0;
  bool resume = false;
  bool progress = false;             // force the progress bar (default: only when stderr is a TTY)
  int stop_after_epochs = 0;         // > 0: return after this many epochs of this call (simulates a kill)
  model::PredictorConfig predictor;  // widths are overwritten from the encoders
  nlohmann::json encoder_json;       // recorded as run.json "encoder"
  std::string dataset;               // recorded in run.json
};

struct TrainResult {
  int epochs_done = 0;  // total, including resumed ones
  int best_epoch = -1;
  double best_val_loss = 0.0;
  bool early_stopped = false;
  double seconds = 0.0;              // this call
  double feature_seconds = 0.0;      // time spent preparing features (cache fill / load)
  std::int64_t frames_computed = 0;  // encoder forward passes for the cache in this call
  std::int64_t frames_loaded = 0;    // frames read from an existing cache
  std::int64_t steps = 0;
  Split split;
};

TrainResult train_predictor(const GazeDataSource& source, model::FrozenEncoders& encoders,
                            const TrainOptions& options);

// The counterfactual-instruction term for logits [B,H,W] (or [B,H*W]) computed with another
// instruction and the actual Gaussian targets [B,H*W]: mean over B of -log(1 - q),
// q = sum_c softmax(logits)_c * target_c / max(target) in [0, 1) (clamped below 1).
torch::Tensor counterfactual_instruction_loss(const torch::Tensor& logits, const torch::Tensor& target);

// lr at optimiser step `step` (0-based) of `total_steps`.
double learning_rate(std::int64_t step, std::int64_t total_steps, double lr, double min_lr, int warmup_steps);

}  // namespace gp::train
