#pragma once
// Closed-loop cue quality over the course of an episode: rollout's cues.csv (closedloop/rollout.h:
// the proxy's drawn cue per request beside the simulated operator's own gaze) joined with the
// same rollout's rollouts.csv by (method, task, episode), so that where and when the cue was off
// can be set against which episodes succeeded.
//
// Error of a request: the distance of the drawn cue from the operator's gaze at that step, in
// 2160-px units (head pixels * 2160 / head_width, the paper's unit), over the requests that have
// both (a request with no cue drawn or no operator sample is counted, not measured).
// Lag k: the cue of step i against the operator's gaze of step i + k; the best lag is the k in
// [-max_lag, max_lag] whose median error over the window's requests is least (negative: the cue
// trails, it is where the operator looked k steps before).
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace gp::analysis {

struct CueOptions {
  int bin_steps = 10;    // width of the error curve's step bins (> 0)
  int window_first = 0;  // the window [window_first, window_end) of steps whose per-episode
  int window_end = -1;   //   median error is set against success; -1: to the episode's end
  int max_lag = 20;      // steps (>= 0)
  int head_width = 224;  // px of the head image the cue and gaze coordinates are in (> 0)
};

// The error curve: requests with step in [first_step, first_step + bin_steps), by outcome.
// Medians are NaN (null in JSON) where the bin has no measured request of that outcome.
struct CueBin {
  int first_step = 0;
  double median_success = 0.0;
  double median_failure = 0.0;
  std::int64_t n_success = 0;
  std::int64_t n_failure = 0;
};

// Episodes sorted by their window error and cut in three (sizes n/3, n/3, the rest).
struct CueTercile {
  double error_low = 0.0;  // the group's smallest and largest episode error
  double error_high = 0.0;
  std::int64_t episodes = 0;
  std::int64_t successes = 0;
};

struct CueRow {
  std::string method;
  std::string task;
  std::int64_t episodes = 0;   // episodes with at least one request
  std::int64_t successes = 0;  // of those
  std::int64_t requests = 0;
  std::int64_t measured = 0;  // requests with a cue and an operator sample
  double median_error = 0.0;  // over measured requests; NaN when none
  double median_error_success = 0.0;
  double median_error_failure = 0.0;
  // The window: episodes with a measured request in it, each scored by its median error there.
  std::int64_t window_episodes = 0;
  // Mann-Whitney of the failures' episode errors against the successes': auc is the probability
  // that a failure's cue was further off than a success's (0.5: error says nothing of success);
  // NaN (and p 1) without both outcomes.
  double auc = 0.0;
  double p_mann_whitney = 1.0;
  std::vector<CueTercile> terciles;  // empty with fewer than 3 window episodes
  int best_lag = 0;
  double error_best_lag = 0.0;  // median error at best_lag and at 0, over the window's requests
  double error_lag0 = 0.0;
  std::vector<CueBin> bins;
};

// Reads both files (header method,task,episode,step,cue_x,cue_y,operator_x,operator_y,
// operator_valid and method,task,episode,success[,error]; other columns ignored; an episode
// with an error is left out, as `stats` leaves it out of every count). A missing column, a
// value that does not parse, an episode of cues.csv absent from rollouts.csv or bad options are
// a gp::UserError naming the file, row and field. Rows ordered by method (first appearance),
// then task; a (method, task) with no measured request is left out.
std::vector<CueRow> summarize_cues(const std::filesystem::path& cues_csv,
                                   const std::filesystem::path& rollouts_csv, const CueOptions& options = {});
std::string format_cues(const std::vector<CueRow>& rows, const CueOptions& options);
nlohmann::json to_json(const std::vector<CueRow>& rows, const CueOptions& options);

}  // namespace gp::analysis
