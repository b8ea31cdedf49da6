#pragma once
// Merging the rollouts.csv files of sharded `gazeprompt rollout --shard I/N` runs (or of any
// runs in the same dialect) into one, for `gazeprompt stats` (docs/scale-out.md).
//
// Every input must have the same header. Rows are kept in input order; a row is identified by
// (method, task, episode): when an identity appears more than once (a resumed run appends a
// new row after an error row), the rows with an empty `error` column win, and two error-free
// rows of one identity are refused (two runs evaluated the same episode). Error rows without
// a successful retry are kept. With the shards of one rollout given in shard order, the output
// lists the rows in the order a single run writes them.
//
// Writes `out` (which must not exist) atomically. Errors: gp::UserError naming FILE:LINE or the
// duplicated identity. Thread-compatible.

#include <cstdint>
#include <filesystem>
#include <vector>

namespace gp::analysis {

struct RolloutMergeSummary {
  std::int64_t files = 0;
  std::int64_t rows = 0;            // rows written
  std::int64_t dropped_errors = 0;  // error rows superseded by an error-free row
};

RolloutMergeSummary merge_rollout_csvs(const std::vector<std::filesystem::path>& in,
                                       const std::filesystem::path& out);

}  // namespace gp::analysis
