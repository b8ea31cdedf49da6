#pragma once
// Reduced-precision inference copies of a predictor run: the vision tower as a FastClipVision
// (model/clip_fast.h) and a copy of the head, both in `dtype` on the run's device. The run's
// own modules stay float32 and untouched, so training, evaluation and any number of streams can
// share one run whatever precision each of them uses.
//
// The text tower is not copied: the instruction is encoded once per change in float32 and its
// tokens are cast to `dtype`.
//
// Thread-safety: reduced_precision() must be called under the run's model mutex (the streaming
// runtime's); the returned copies are then used under the same mutex.

#include <torch/torch.h>

#include <memory>

#include "model/clip_fast.h"
#include "model/predictor.h"
#include "model/predictor_run.h"

namespace gp::model {

struct ReducedPrecision {
  torch::Dtype dtype;
  FastClipVision vision;
  GazePredictor head;  // eval mode, same weights as the run's head, in dtype
};

// The run's copies in `dtype`, made on the first call and kept in the run (later calls with the
// same dtype return them; another dtype replaces them).
std::shared_ptr<ReducedPrecision> reduced_precision(PredictorRun& run, torch::Dtype dtype);

// A copy of `head` (same config and weights) in `dtype` on `device`, eval mode; its final 3x3
// convolution (the only Conv2d: it makes the logits) stays float32, so the logits are float32.
GazePredictor copy_head(const GazePredictor& head, torch::Dtype dtype, torch::Device device);

}  // namespace gp::model
