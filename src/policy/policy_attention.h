#pragma once
// Does a policy look where the operator looked? The share of a policy's language-to-vision
// attention (PolicyRunner::last_attention, [G*G] over the head patch grid) that lies on the
// recorded gaze, over the frames of a LeRobot dataset (docs/policy.md, "Attention on the gaze").
// Run on a gaze-prompted export and on the same suite without prompts, it says whether the
// crosshair pulls the attention; on the aux-loss policy, whether the KL term did its job.
//
// Per frame with a valid gaze: T the gaze target over the grid (policy_data.h: the dataset's
// observation.gaze_heatmap, else a Gaussian of sigma 1 patch at observation.gaze; sums to 1),
// A the attention after act() on the frame's three images, state and instruction:
//   overlap   = sum_g A[g] T[g]              (a uniform A gives 1 / G^2)
//   near_mass = sum of A over the 3x3 cells around T's largest cell (clipped at the border)
//   near_chance = those cells' share of the grid (what a uniform A puts there)
// Reported as means over the frames, per task.
// Thread-safety: uses the runners (whose act() is serialised); no state of its own.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "policy/policy_run.h"

namespace gp::policy {

struct GazeAttention {
  std::string task;  // "t1".."t6" (or the instruction for datasets without sim truth)
  int frames = 0;    // frames with a valid gaze that were scored
  double overlap = 0.0;
  double overlap_chance = 0.0;  // 1 / G^2
  double near_mass = 0.0;
  double near_chance = 0.0;
};

// {"frames", "overlap", "overlap_chance", "near_mass", "near_chance"} (the task is the caller's key).
nlohmann::json to_json(const GazeAttention& a);

struct GazeAttentionOptions {
  std::filesystem::path dataset;
  std::vector<std::string> tasks;  // empty: every task of the dataset
  int frame_stride = 5;            // score frames 0, K, 2K, ... of each episode
  int max_frames_per_task = 400;   // at most this many per task, the first ones in episode order
};

// gp::UserError for a dataset the policy cannot read (missing cameras, other image sizes, no
// gaze) or bad options.
std::vector<GazeAttention> gaze_attention(PolicyRunner& runner, const GazeAttentionOptions& options);

// Several policies over one decoding of the dataset: result[i] is what gaze_attention(*runners[i],
// options) returns. The policies must share one head patch grid (UserError otherwise).
std::vector<std::vector<GazeAttention>> gaze_attention(const std::vector<PolicyRunner*>& runners,
                                                       const GazeAttentionOptions& options);

}  // namespace gp::policy
