#pragma once
// Policy-rollout statistics: the paper's result tables (tab:main_results, tab:cue_ablation,
// fig:multitask, fig:stagewise, app:robustness) from a CSV of individual rollouts.
//
// CSV format (RFC-4180-lite: comma separated, a field may be double-quoted to hold commas, ""
// inside quotes is a quote; one record per line; '#' lines and blank lines ignored):
//   method,task,success[,stage]
//   vanilla,T1,0,2
//   gaze-prompt,T1,1,6
// `gazeprompt rollout` writes the same format with informational columns, which are accepted and
// ignored (kInformationalColumns), and an `error` column: a row whose error is non-empty is an
// episode that could not be run (not a failure) and is left out of every count.
// success is 0 or 1. stage (optional column; a row may leave it empty) is the highest stage the
// rollout reached, an integer in [0, 1000] (0 = none). The stage-wise curve of a
// method on a task gives, for each k = 1..max stage, the percentage of rollouts that reached
// at least stage k (fig:stagewise (a); per-item outcomes such as Bus Table's (b) are separate
// tasks, e.g. "T3/plate"). Column order is taken from the header; extra columns are an error.
//
// Rates and intervals in the outputs are percentages. Methods and tasks keep their order of
// first appearance in the file; "pooled" is the row over all tasks of a method.

#include <array>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace gp::analysis {

struct Rollout {
  std::string method;
  std::string task;
  bool success = false;
  std::optional<std::int64_t> stage;
};

// Parses CSV text; `source` names the file in error messages ("FILE:LINE: column 'success' ...").
std::vector<Rollout> parse_rollouts_csv(const std::string& text, const std::string& source);
std::vector<Rollout> read_rollouts_csv(const std::filesystem::path& path);

inline constexpr const char* kPooledTask = "pooled";
inline constexpr std::array<const char*, 6> kInformationalColumns = {"episode",  "seed",  "instruction",
                                                                     "progress", "steps", "seconds"};
// A CSV file in the same dialect, split into its header and records (every record has the
// header's field count, else gp::UserError naming SOURCE:LINE).
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};
CsvTable parse_csv_table(const std::string& text, const std::string& source);
// The index of column `name` in t.header; gp::UserError "<source>: no column '<name>'" without it.
std::size_t csv_column(const CsvTable& t, const std::string& name, const std::string& source);
// Field `col` of record `row` (0-based) as a finite number; gp::UserError
// "<source>: row <row + 1>: '<column>' is '<value>', not a number" otherwise.
double csv_number(const CsvTable& t, std::size_t row, std::size_t col, const std::string& source);

// One CSV field as parse_rollouts_csv reads it back: quoted when it holds a comma, quote or
// leading/trailing space.
std::string csv_field(const std::string& value);

struct RateRow {
  std::string method;
  std::string task;  // or kPooledTask
  std::int64_t n = 0;
  std::int64_t successes = 0;
  double rate = 0.0;         // percent
  double wilson_low = 0.0;   // percent
  double wilson_high = 0.0;  // percent
};

struct Comparison {
  std::string method;
  std::string baseline;
  std::string task;            // or kPooledTask
  double delta_pts = 0.0;      // rate(method) - rate(baseline), percentage points
  double p_fisher = 1.0;       // two-sided Fisher exact test on the two 2x2 counts
  double headroom_gain = 0.0;  // percent; NaN when the baseline succeeds always
};

struct StageCurve {
  std::string method;
  std::string task;
  std::int64_t n = 0;
  double mean_stage = 0.0;          // mean highest stage reached
  std::vector<double> reached_pct;  // [k-1] = % of rollouts with stage >= k, k = 1..K
};

struct RolloutTables {
  std::vector<std::string> methods;     // order of first appearance
  std::vector<std::string> tasks;       // order of first appearance (no "pooled")
  std::vector<RateRow> rates;           // per method: each task it has, then pooled (if > 1 task)
  std::vector<Comparison> comparisons;  // empty without a baseline
  std::vector<StageCurve> stages;       // empty without a stage column
};

// Builds every table. `baseline` (a method name) must occur in the rollouts when given;
// comparisons are made on the tasks both methods have, and pooled over those tasks.
RolloutTables summarize_rollouts(const std::vector<Rollout>& rollouts,
                                 const std::optional<std::string>& baseline);

// {"rates": [...], "comparisons": [...], "stages": [...]} with the field names above.
nlohmann::json to_json(const RolloutTables& tables);
// Human-readable tables (fixed-width text).
std::string format_tables(const RolloutTables& tables);

}  // namespace gp::analysis
