#pragma once
// A LeRobot dataset held in memory for policy training (docs/policy.md): every frame of the
// three cameras as uint8 CHW tensors, state and action, the episode's instruction, and, for
// the aux-loss method, a gaze target over the head patch grid.
//
// Cameras: observation.images.cam_high (head; its stored size is the policy's head_size),
// observation.images.cam_left_wrist, observation.images.cam_right_wrist. Numeric features:
// observation.state [14], action [14]. Gaze targets ([N, G*G], rows sum to 1, zero rows where
// the tracker had no sample): the dataset's observation.gaze_heatmap when it has G*G values
// (`export --aux-targets G`), else computed from observation.gaze / observation.gaze_valid with
// prompt::gaze_heatmap (sigma 1 patch). A missing camera or feature is a gp::UserError naming
// the dataset and the key.
// Frame stride K (LoadOptions::frame_stride): the images are kept only for frames t = 0, K, 2K,
// ... of each episode (state, action and gaze stay for every frame, so every kept frame keeps
// its full action chunk); at 15 fps neighbouring frames are near-duplicates, and the images are
// what fills the memory (about 225 kB a frame for a 224 head and two 128x96 wrists). Before
// anything is decoded the images' size is compared with the memory the system reports available
// (/proc/meminfo MemAvailable); more than 90% of it (or than LoadOptions::memory_limit) is a
// gp::UserError giving both sizes.
// Thread-safety: immutable after load.

#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace gp::policy {

inline constexpr const char* kHeadKey = "observation.images.cam_high";
inline constexpr const char* kLeftKey = "observation.images.cam_left_wrist";
inline constexpr const char* kRightKey = "observation.images.cam_right_wrist";

struct PolicyEpisode {
  int source = 0;                  // which of the loaded datasets (load_policy_data's roots)
  std::int64_t episode_index = 0;  // in that dataset
  std::string task;                // "t1".."t6" from meta/sim_truth.json, else the instruction
  std::string instruction;         // the episode's first task string
  std::int64_t first = 0;          // row of its first frame in PolicyData's per-frame tensors
  std::int64_t length = 0;
};

struct PolicyData {
  std::filesystem::path root;  // the first dataset
  int fps = 15;
  std::vector<PolicyEpisode> episodes;
  int frame_stride = 1;
  torch::Tensor head, left, right;        // uint8 [M,3,H,W], the kept frames' images
  torch::Tensor image_row;                // int64 [N]: the frame's row in head/left/right, -1 if not kept
  torch::Tensor state, action;            // float32 [N,14]
  torch::Tensor gaze_target;              // float32 [N,G*G], undefined unless requested
  std::vector<std::string> instructions;  // distinct, in order of first appearance
  std::vector<std::int32_t> frame_instruction;  // [N] index into instructions
  std::int64_t frames() const { return state.defined() ? state.size(0) : 0; }
};

struct LoadOptions {
  std::vector<std::string> tasks;  // empty: every episode; else only these tasks ("t1", ...)
  int gaze_grid = 0;               // > 0: fill gaze_target for a G x G grid
  int frame_stride = 1;            // >= 1: keep the images of every frame_stride-th frame
  std::uint64_t memory_limit = 0;  // bytes the images may take; 0: 90% of MemAvailable
  std::function<void(std::int64_t done, std::int64_t total)> progress;  // episodes decoded
};

PolicyData load_policy_data(const std::filesystem::path& root, const LoadOptions& options = {});
// Several datasets as one (e.g. suites of several seeds): their episodes in the order given,
// each dataset's in its own order. Camera sizes and fps must agree (gp::UserError naming the
// dataset that differs); the memory check covers all of them together. `root` is the first.
PolicyData load_policy_data(const std::vector<std::filesystem::path>& roots, const LoadOptions& options = {});

struct NormStats {
  std::vector<float> state_mean, state_std, action_mean, action_std;  // [14] each; std >= 1e-3
  nlohmann::json to_json() const;
  static NormStats from_json(const nlohmann::json& j, const std::string& source);
};

// Per-dimension mean and std over the rows of the given episodes: of the state, and of every
// chunk target action[chunk_rows[r][k]] - delta_mask * state[r] (policy_model.h delta_mask;
// zeros: absolute actions), k = 0 .. horizon - 1.
NormStats compute_norm_stats(const PolicyData& data, const std::vector<std::int64_t>& episode_positions,
                             const torch::Tensor& delta_mask, const torch::Tensor& chunk_rows);

// The rows of every row's action chunk: rows r .. r + horizon - 1 of its episode, the last one
// repeated past the episode's end. int64 [N, horizon].
torch::Tensor chunk_rows(const PolicyData& data, int horizon);

}  // namespace gp::policy
