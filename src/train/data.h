#pragma once
// Gaze training data: episodes with per-frame gaze, the train/validation split, the sampled
// timesteps and the task-balanced sampler (paper tab:impl "Sampling").
//
// Gaze is in the stored head image's pixels (core/image.h convention); the trainer scales it to
// the 224 grid by (224 / width, 224 / height).
// Thread-safety: a GazeDataSource may be read from one thread at a time.

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/image.h"

namespace gp::train {

struct GazeEpisode {
  std::int64_t episode_index = 0;
  std::string task;         // task id: sim_truth's "t1".."t6", else the instruction string
  std::string instruction;  // the episode's instruction (first task string)
  std::int64_t length = 0;  // frames
  std::vector<Vec2> gaze;   // [length], stored pixels
  nlohmann::json truth;     // the episode's meta/sim_truth.json entry, or null
};

class GazeDataSource {
 public:
  virtual ~GazeDataSource() = default;
  virtual const std::vector<GazeEpisode>& episodes() const = 0;
  virtual int width() const = 0;  // stored head image size
  virtual int height() const = 0;
  // Changes whenever the data could have changed (keys the feature cache).
  virtual std::string identity() const = 0;
  // Decodes frames of one episode; `frames` sorted ascending, unique, within [0, length).
  virtual std::vector<ImageRGB8> read_frames(std::int64_t episode_index,
                                             const std::vector<std::int64_t>& frames) const = 0;

  const GazeEpisode& episode(std::int64_t episode_index) const;
};

// A LeRobot dataset with observation.gaze. camera: the head camera key; empty picks the first
// camera whose key contains "high" or "head", else the first camera. Identity: hash of
// meta/info.json, meta/sim_truth.json and the names, sizes and mtimes of every file under data/
// and videos/. UserError naming the dataset when observation.gaze is absent.
std::unique_ptr<GazeDataSource> open_lerobot_gaze(const std::filesystem::path& root,
                                                  const std::string& camera = "");

// The meta/sim_truth.json entry of each episode when the file exists (keyed by episode index).
// Accepted layouts: a list of entries, {"episodes": [...]}, or {"<index>": entry}; an entry's
// index is its "episode_index" field, else its position.
std::map<std::int64_t, nlohmann::json> read_sim_truth(const std::filesystem::path& root);
// "t1".."t6" from an entry's "task" / "task_id" field, or "" when absent.
std::string sim_truth_task(const nlohmann::json& entry);

// train: fitted on; val: model selection (best epoch, the readout's EMA alpha); test: never
// touched by training or selection (empty unless asked for), what held-out claims are scored on.
struct Split {
  std::vector<std::int64_t> train, val, test;       // episode indices, ascending, disjoint
  nlohmann::json to_json() const;                   // {"train", "val", "test"}
  static Split from_json(const nlohmann::json& j);  // "test" may be absent (runs before it existed)
  // "train" | "val" | "test"; throws gp::UserError naming anything else.
  const std::vector<std::int64_t>& named(const std::string& name) const;
};

// Episode-level split, stratified by task: per task a seeded shuffle; the first
// round(val_fraction * n) episodes (at least 1 when the task has >= 2 episodes) go to
// validation, the next round(test_fraction * n) (at least 1 when test_fraction > 0 and at least
// two episodes remain after validation) to test, the rest to training, which always keeps at least one. The
// validation episodes are those test_fraction = 0 would choose.
Split split_episodes(const std::vector<GazeEpisode>& episodes, double val_fraction, std::uint64_t seed,
                     double test_fraction = 0.0);

// Number of sampled timesteps of an episode of `length` frames: clamp(round(length / 15), 25,
// 80), at most length (25 for a ~7 s episode at 30 fps, 80 for >= 40 s).
int timesteps_for_length(std::int64_t length);

struct Sample {
  std::int64_t episode_index = 0;
  std::int64_t frame = 0;
};

// Timesteps of each episode: evenly spaced strata with one seeded uniform draw in each.
std::vector<Sample> sample_timesteps(const std::vector<GazeEpisode>& episodes,
                                     const std::vector<std::int64_t>& which, std::uint64_t seed);

// Frames a sample's N-frame window reads: t-N+1 .. t clamped at 0 (so early frames repeat the first).
std::vector<std::int64_t> window_frames(std::int64_t t, int num_frames);

// Task-balanced sampling with replacement: each task has equal total probability, split evenly
// over its samples. The draw for epoch e is a pure function of (seed, e), so the sampler's
// whole state is the epoch number (checkpointed by the trainer).
class TaskBalancedSampler {
 public:
  TaskBalancedSampler(const std::vector<Sample>& samples, const std::vector<std::string>& sample_tasks,
                      std::uint64_t seed);
  std::vector<std::size_t> epoch_order(std::int64_t epoch, std::size_t count) const;
  const std::vector<double>& weights() const { return weights_; }

 private:
  std::vector<double> weights_;
  std::uint64_t seed_;
};

}  // namespace gp::train
