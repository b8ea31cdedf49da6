#pragma once
// The readout a predictor run records (run.json "readout", written by train::select_readout):
// the causal EMA's alpha applied to the soft-argmax gaze, per frame (core/heatmap.h Ema). Every
// consumer of a run (evaluation, the streaming runtime, serve, the Python package) uses it unless
// told otherwise; a run without it (trained before selection existed, or by sweep-sigma, which
// compares sigmas at one readout) reads kDefaultEmaAlpha.

#include <nlohmann/json.hpp>

namespace gp::model {

inline constexpr double kDefaultEmaAlpha = 0.2;

// run.json "readout.ema_alpha" when present, else kDefaultEmaAlpha.
inline double run_ema_alpha(const nlohmann::json& run) {
  if (run.contains("readout") && run["readout"].contains("ema_alpha") &&
      run["readout"]["ema_alpha"].is_number())
    return run["readout"]["ema_alpha"].get<double>();
  return kDefaultEmaAlpha;
}

// The alpha to use: `requested` when it is > 0, else the run's.
inline double resolve_ema_alpha(double requested, const nlohmann::json& run) {
  return requested > 0.0 ? requested : run_ema_alpha(run);
}

}  // namespace gp::model
