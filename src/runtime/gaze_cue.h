#pragma once
// The predicted-gaze cue source (paper `sec:method:rendering` at deployment): a
// StreamingPredictor behind gp::CueSource (core/cue.h), instruction included, so the proxy and the
// dataset exporter treat it like every other cue.
//
// next(frame, t) runs one streaming step and returns the EMA-smoothed gaze (frame pixels) and
// its confidence in [0, 1] (runtime/streaming_predictor.h: the 3x3 peak mass relative to a
// perfect prediction of the run's training target). Cues whose confidence is below
// `min_confidence` come back with no point (nothing is drawn) but keep the confidence.
// reset() starts a new episode (cache and EMA cleared). Not thread-safe (one per stream).

#include <memory>
#include <mutex>
#include <string>

#include "core/cue.h"
#include "runtime/streaming_predictor.h"

namespace gp::runtime {

struct GazeCueOptions {
  StreamingOptions streaming{};
  double min_confidence = 0.0;              // in [0, 1]; 0 draws every cue
  std::shared_ptr<std::mutex> model_mutex;  // shared by every cue on one run; made if null
};

class GazeCue : public CueSource {
 public:
  GazeCue(std::shared_ptr<model::PredictorRun> run, GazeCueOptions options = {});

  Cue next(ConstImageView frame, double t_seconds) override;
  void reset() override { predictor_.reset(); }
  std::string name() const override { return "gaze"; }
  void set_instruction(std::string_view instruction) override { predictor_.set_instruction(instruction); }

  const GazeStep& last_step() const { return last_; }
  StreamingPredictor& predictor() { return predictor_; }

 private:
  GazeCueOptions options_;
  StreamingPredictor predictor_;
  GazeStep last_;
};

}  // namespace gp::runtime
