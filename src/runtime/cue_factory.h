#pragma once
// Every cue source behind one interface (core/cue.h), so ablations are a flag:
// "gaze" (the streaming predictor, needs a predictor run) and core's "kalman-future",
// "current", "random", "none".

#include <functional>
#include <memory>
#include <string>

#include "core/cue.h"
#include "model/predictor_run.h"
#include "runtime/gaze_cue.h"

namespace gp::runtime {

// "gaze" needs `predictor_run` (gp::UserError when it is null); other names go to
// make_position_cue. Unknown names throw gp::UserError listing the valid ones.
std::unique_ptr<CueSource> make_cue(const std::string& name, const CueOptions& options,
                                    std::shared_ptr<model::PredictorRun> predictor_run,
                                    const GazeCueOptions& gaze_options = {});

// For servers: loads the run once (for "gaze"; `device` "cpu", "cuda" or "cuda:N") and returns
// a factory whose every call builds a fresh cue with its own streaming state; all gaze cues
// share the modules under one mutex. Each call to the factory for "random" gets seed
// options.seed + k for the k-th call. `background` wraps each cue in an AsyncCue. `bf16` is
// StreamingOptions::bf16 (false: `--fp32`).
std::function<std::unique_ptr<CueSource>()> make_cue_factory(
    const std::string& name, const CueOptions& options, const std::string& predictor_run_dir,
    const std::string& device, bool background = false, double min_confidence = 0.0, bool bf16 = true);

}  // namespace gp::runtime
