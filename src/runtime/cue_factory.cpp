#include "runtime/cue_factory.h"

#include <atomic>

#include "core/error.h"
#include "model/device.h"
#include "runtime/async_cue.h"

namespace gp::runtime {

std::unique_ptr<CueSource> make_cue(const std::string& name, const CueOptions& options,
                                    std::shared_ptr<model::PredictorRun> predictor_run,
                                    const GazeCueOptions& gaze_options) {
  if (name == "gaze") {
    if (!predictor_run) throw UserError("cue 'gaze' needs a predictor run (--predictor RUN)");
    return std::make_unique<GazeCue>(std::move(predictor_run), gaze_options);
  }
  return make_position_cue(name, options);
}

std::function<std::unique_ptr<CueSource>()> make_cue_factory(const std::string& name,
                                                             const CueOptions& options,
                                                             const std::string& predictor_run_dir,
                                                             const std::string& device, bool background,
                                                             double min_confidence, bool bf16) {
  std::shared_ptr<model::PredictorRun> run;
  GazeCueOptions gaze;
  gaze.min_confidence = min_confidence;
  gaze.streaming.bf16 = bf16;
  if (name == "gaze") {
    if (predictor_run_dir.empty()) throw UserError("cue 'gaze' needs a predictor run (--predictor RUN)");
    run = std::make_shared<model::PredictorRun>(
        model::load_predictor_run(predictor_run_dir, model::parse_device(device)));
    gaze.model_mutex = std::make_shared<std::mutex>();
  } else {
    make_position_cue(name, options);  // validates the name now
  }
  auto counter = std::make_shared<std::atomic<unsigned long long>>(0);
  return [=]() -> std::unique_ptr<CueSource> {
    CueOptions o = options;
    o.seed = options.seed + counter->fetch_add(1);
    auto cue = make_cue(name, o, run, gaze);
    if (background) return std::make_unique<AsyncCue>(std::move(cue));
    return cue;
  };
}

}  // namespace gp::runtime
