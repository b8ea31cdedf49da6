#pragma once
// On-disk cache of frozen CLIP vision tokens, one file per episode.
//
// Layout: <cache_dir>/<key>/ep<episode_index>.pt, a torch archive with "frames" [K] int64
// (ascending) and "tokens" [K,196,Dv] float16. key = 16 hex digits of FNV-1a over the encoder's
// feature identity (config + weights hash + the precision features are computed in,
// FrozenEncoders::feature_identity) and the data source identity, so a changed encoder or
// dataset lands in a fresh directory (the stale one is never read). A file grows when new
// frames are requested; it is rewritten atomically (temp + rename), so a killed run leaves a
// valid cache. The cache is shared by runs and sigma sweeps on the same encoder + dataset.
// Loaded episodes stay in memory (float16): RAM ~ 196 * Dv * 2 bytes per cached frame.
// Thread-safety: one thread at a time.

#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "model/predictor_run.h"
#include "train/data.h"

namespace gp::train {

class FeatureCache {
 public:
  // cache_dir empty: in-memory only (nothing persisted).
  FeatureCache(std::filesystem::path cache_dir, model::FrozenEncoders& encoders,
               const GazeDataSource& source);

  // Makes sure the given frames of an episode are available (computing and storing missing ones).
  void ensure(std::int64_t episode_index, std::vector<std::int64_t> frames);
  // [n,196,Dv] float32 on the CPU for these frames (ensure()s them first).
  torch::Tensor get(std::int64_t episode_index, const std::vector<std::int64_t>& frames);

  const std::string& key() const { return key_; }
  std::filesystem::path directory() const;
  std::int64_t frames_computed() const { return computed_; }
  std::int64_t frames_loaded() const { return loaded_; }

 private:
  struct Entry {
    std::map<std::int64_t, std::int64_t> row;  // frame -> row of tokens
    torch::Tensor tokens;                      // [K,196,Dv] float16
    bool loaded = false;
  };
  Entry& entry(std::int64_t episode_index);
  void store(std::int64_t episode_index, const Entry& e) const;

  std::filesystem::path cache_dir_;
  model::FrozenEncoders& encoders_;
  const GazeDataSource& source_;
  std::string key_;
  std::map<std::int64_t, Entry> entries_;
  std::int64_t computed_ = 0, loaded_ = 0;
};

// Encodes frames straight from the source (no cache): [n,196,Dv] float32 CPU.
torch::Tensor encode_frames_uncached(model::FrozenEncoders& encoders, const GazeDataSource& source,
                                     std::int64_t episode_index, const std::vector<std::int64_t>& frames);

}  // namespace gp::train
