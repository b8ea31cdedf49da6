#pragma once
// `gazeprompt policy-train`: behaviour cloning of the visuomotor policy (policy_model.h) on a
// LeRobot dataset (docs/policy.md).
//
// Loss: L1 between the predicted and the recorded action chunk (actions t .. t+H-1, the last
// action repeated past the episode's end), both normalised per dimension with the training
// split's mean/std; plus, when aux_gaze_weight > 0, aux_gaze_weight * KL(gaze target ||
// language-to-vision attention) over the head patch grid (the paper's aux-loss baseline; frames
// without a valid gaze contribute no KL). AdamW, linear warm-up then cosine to min_lr. An epoch
// draws as many task-balanced frames (with replacement, train::TaskBalancedSampler) as the
// training split has (with frame_stride K: of its every K-th frame). Episode-level validation split
// (train::split_episodes, stratified by task); validation L1 on every validation frame (every K-th
// with frame_stride K) after each epoch; model.pt holds the epoch with the lowest validation L1.
//
// Run directory:
//   run.json      {"kind": "gazeprompt-policy", "config", "norm", "encoder", "dataset", "tasks",
//                  "datasets", "instructions", "aux_gaze_weight", "seed", "commit", "split", "train": {...}}
//   model.pt      best weights; encoder/ the tiny text tower when it is the tiny one
//   metrics.jsonl {"kind":"step","step","epoch","loss","l1"[,"kl"],"lr"} per step,
//                 {"kind":"epoch","epoch","train_l1","val_l1","seconds"} per epoch
//   checkpoint/   train/checkpoint_dir.h, replaced atomically after every epoch; resume = true
//                 continues from it and gives the weights an uninterrupted run gives (same
//                 machine and thread count).
// run.json and model.pt are written atomically; a run is complete when run.json has "done".

#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "policy/policy_model.h"

namespace gp::policy {

struct PolicyTrainOptions {
  std::filesystem::path dataset;
  // Trained on together with `dataset` (policy_data.h: one dataset of all their episodes); the
  // split then names an episode (dataset << 32) + its index, dataset 0 being `dataset`.
  std::vector<std::filesystem::path> extra_datasets;
  std::filesystem::path out;
  std::vector<std::string> tasks;  // empty: every task in the dataset
  double aux_gaze_weight = 0.0;
  std::string clip_dir;  // empty: the tiny random text tower (train/encoder_choice.h)
  PolicyConfig config;   // sizes from the dataset overwrite head/wrist/text fields
  int epochs = 20;
  int batch_size = 64;
  double lr = 1e-3;
  double min_lr = 1e-5;
  int warmup_steps = 100;
  double weight_decay = 1e-4;
  double val_fraction = 0.1;
  // Random-shift augmentation of the training batches (DrQ-style): every image of a sample is
  // moved by an offset drawn uniformly from [-augment_shift, augment_shift] px on each axis, the
  // edge pixels repeated into the gap; 0 turns it off. Validation batches are never shifted. The
  // aux-loss gaze target is not moved (a few px is a fraction of one 16-px head cell).
  int augment_shift = 0;
  // Train and validate on every frame_stride-th frame of each episode (t = 0, K, 2K, ...), each
  // with its full action chunk; only those frames' images are decoded into memory
  // (policy_data.h). 1: every frame.
  int frame_stride = 1;
  std::uint64_t seed = 0;
  int threads = 0;  // torch intra-op threads; 0 keeps torch's default
  bool resume = false;
  bool progress = false;      // progress bar on stderr
  int stop_after_epochs = 0;  // > 0: return after this many epochs of this call (tests of resume)
  std::function<void(const std::string&)> log;
};

struct PolicyTrainResult {
  int epochs_done = 0;
  int best_epoch = -1;
  double best_val_l1 = 0.0;
  std::int64_t steps = 0;
  std::int64_t parameters = 0;
  double seconds = 0.0;       // this call
  double load_seconds = 0.0;  // decoding the dataset
  double step_ms = 0.0;       // mean optimiser step time of this call
};

PolicyTrainResult train_policy(const PolicyTrainOptions& options);

}  // namespace gp::policy
