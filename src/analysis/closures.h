#pragma once
// Where grasps go wrong: a summary of rollout's closures.csv (closedloop/rollout.h), one row per
// (method, task): how many closures took something, and how far the misses were from the nearest
// candidate. Distances in metres in the input, centimetres in the table.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace gp::analysis {

struct ClosureRow {
  std::string method;
  std::string task;
  std::int64_t episodes = 0;  // distinct episodes with at least one closure
  std::int64_t closures = 0;
  std::int64_t took = 0;
  std::int64_t misses = 0;         // closures that took nothing with a candidate to measure
  double median_miss_xy_cm = 0.0;  // over the misses (0 when none)
  double median_miss_z_cm = 0.0;   // height above the candidate's grasp point
  std::int64_t near_misses = 0;    // within 5 cm horizontally and 8 cm vertically
  std::int64_t far_misses = 0;     // more than 10 cm horizontally
};

// Reads closures.csv (header method,task,episode,arm,step,took,nearest,dxy_m,dz_m; other
// columns ignored). A missing column or a number that does not parse is a gp::UserError naming
// the file, line and field. Rows ordered by method (first appearance), then task.
std::vector<ClosureRow> summarize_closures(const std::filesystem::path& csv);
std::string format_closures(const std::vector<ClosureRow>& rows);
nlohmann::json to_json(const std::vector<ClosureRow>& rows);

}  // namespace gp::analysis
