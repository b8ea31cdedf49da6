#pragma once
// openpi's normalisation statistics (`gazeprompt norm-stats`): norm_stats.json as openpi's
// scripts/compute_norm_stats.py writes it, {"norm_stats": {"state": {"mean", "std", "q01",
// "q99"}, "actions": {...}}}, computed from a LeRobot dataset (v3.0 or v2.1) without openpi.
//
// Method (openpi's RunningStats, shared/normalize.py): frames are visited in dataset order, one
// update per frame (state: 1 row; actions: the frame's action chunk, action_horizon rows);
// mean and mean of squares are running means, std = sqrt(max(0, E[x^2] - E[x]^2)) (population);
// q01/q99 come from a 5000-bin histogram per dimension spanning [min - 1e-10, max + 1e-10],
// re-binned by the old bins' left edges whenever min or max grows, and read as the left edge of
// the first bin whose cumulative count reaches q * count.
//
// openpi computes the stats after its config's data transforms. The ones reproduced here:
//   action_horizon H   the chunk openpi's loader reads with delta_timestamps: actions of frames
//                      t .. t+H-1 of the episode, clamped to its last frame (LeRobot's padding);
//   aloha_adapt_to_pi  AlohaInputs(adapt_to_pi=True): joint sign flips and the gripper
//                      conversions of dims 6 and 13 (state: to angular; actions: inverse);
//   delta_mask         DeltaActions(mask): actions[..., i] -= state[i] where mask[i] (after the
//                      ALOHA conversion, as openpi orders them).
//
// Errors: gp::UserError naming the dataset, key or value. Thread-compatible.

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace gp::io {

// openpi's RunningStats over row vectors of a fixed length.
class RunningStats {
 public:
  static constexpr int kBins = 5000;
  // Adds n rows of `dim` values each (row-major).
  void update(const double* rows, std::int64_t n, std::int64_t dim);
  std::int64_t count() const { return count_; }
  // {"mean", "std", "q01", "q99"}; throws UserError with fewer than 2 rows.
  nlohmann::ordered_json statistics() const;

 private:
  void rebin();
  void add_to_histograms(const double* rows, std::int64_t n);
  std::int64_t count_ = 0;
  std::int64_t dim_ = 0;
  std::vector<double> mean_, mean_sq_, min_, max_;
  std::vector<std::vector<double>> hist_, edges_;
};

struct NormStatsOptions {
  std::filesystem::path dataset;
  std::string state_key = "observation.state";
  std::string action_key = "action";
  int action_horizon = 1;
  bool aloha_adapt_to_pi = false;
  std::vector<bool> delta_mask;  // empty: no DeltaActions
};

// The whole norm_stats.json document.
nlohmann::ordered_json compute_norm_stats(const NormStatsOptions& options);

// openpi's make_bool_mask: "6,-1,6,-1" -> 6 x true, 1 x false, 6 x true, 1 x false.
std::vector<bool> parse_bool_mask(const std::string& spec);

}  // namespace gp::io
