#include "runtime/gaze_cue.h"

namespace gp::runtime {

GazeCue::GazeCue(std::shared_ptr<model::PredictorRun> run, GazeCueOptions options)
    : options_(options), predictor_(std::move(run), options.streaming, options.model_mutex) {}

Cue GazeCue::next(ConstImageView frame, double /*t_seconds*/) {
  last_ = predictor_.step(frame);
  Cue cue;
  cue.confidence = last_.confidence;
  if (last_.confidence >= options_.min_confidence) cue.point = last_.gaze;
  return cue;
}

}  // namespace gp::runtime
