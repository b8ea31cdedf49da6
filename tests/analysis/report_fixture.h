#pragma once
// Writes a small predictor run directory (metrics.jsonl, eval.json, sigma_sweep.json,
// eval_samples.json with PNG frames and heatmaps) and a rollout CSV for report tests.
#include <filesystem>
#include <vector>

#include "analysis/anticipation.h"

namespace gp::analysis::testing {

void write_run_fixture(const std::filesystem::path& run);
void write_rollouts_fixture(const std::filesystem::path& csv);
std::vector<LeadSample> lead_fixture();

}  // namespace gp::analysis::testing
