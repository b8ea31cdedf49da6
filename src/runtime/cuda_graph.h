#pragma once
// A CUDA graph of one step body, for the streaming predictor's CUDA path
// (runtime/streaming_predictor.h): the body's kernels are recorded once and replayed per step,
// so a step costs one graph launch instead of hundreds of kernel launches.
//
// Contract for `body`: it reads only tensors whose storage outlives the graph and never moves
// (static input buffers, index tensors updated in place, module weights), has no host
// synchronisation, and returns a tensor the graph then owns (its memory is the graph's pool and
// is rewritten by every replay). Running it twice in a row must be harmless (the warm-up runs
// it eagerly before capture, as CUDA graphs need).
//
// Built only where libtorch has CUDA and the CUDA runtime headers were found (GP_CUDA_GRAPHS);
// elsewhere available() is false and constructing one throws gp::UserError.
// Thread-safety: one CapturedStep per stream; capture and replay run on the calling thread's
// current device, on a stream from libtorch's pool (capture) and the current stream (replay).

#include <torch/types.h>

#include <functional>
#include <memory>

namespace gp::runtime {

class CapturedStep {
 public:
  static bool available();

  // Runs `body` `warmups` times eagerly on a side stream, then captures one call.
  explicit CapturedStep(const std::function<torch::Tensor()>& body, int warmups = 2);
  ~CapturedStep();
  CapturedStep(const CapturedStep&) = delete;
  CapturedStep& operator=(const CapturedStep&) = delete;

  // Launches the graph on the current stream; returns the body's output (rewritten in place).
  const torch::Tensor& replay();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gp::runtime
