#include "runtime/cuda_graph.h"

#include "core/error.h"

#if GP_CUDA_GRAPHS
#include <ATen/cuda/CUDAGraph.h>
#include <c10/cuda/CUDAGuard.h>
#include <c10/cuda/CUDAStream.h>
#include <torch/cuda.h>
#endif

namespace gp::runtime {

#if GP_CUDA_GRAPHS

struct CapturedStep::Impl {
  at::cuda::CUDAGraph graph;
  torch::Tensor output;
};

bool CapturedStep::available() { return true; }

CapturedStep::CapturedStep(const std::function<torch::Tensor()>& body, int warmups) : impl_(new Impl) {
  auto side = c10::cuda::getStreamFromPool();
  torch::cuda::synchronize();  // the side stream starts after everything queued so far
  {
    const c10::cuda::CUDAStreamGuard guard(side);
    for (int i = 0; i < warmups; ++i) body();
    // Thread-local capture: another thread's CUDA calls (another stream's step) do not break it.
    impl_->graph.capture_begin({0, 0}, cudaStreamCaptureModeThreadLocal);
    impl_->output = body();
    impl_->graph.capture_end();
  }
  torch::cuda::synchronize();
}

CapturedStep::~CapturedStep() = default;

const torch::Tensor& CapturedStep::replay() {
  impl_->graph.replay();
  return impl_->output;
}

#else

struct CapturedStep::Impl {};

bool CapturedStep::available() { return false; }

CapturedStep::CapturedStep(const std::function<torch::Tensor()>& /*body*/, int /*warmups*/) {
  throw UserError(
      "CUDA graphs are not available in this build (libtorch without CUDA, or no CUDA runtime headers)");
}

CapturedStep::~CapturedStep() = default;

const torch::Tensor& CapturedStep::replay() {
  throw UserError("CUDA graphs are not available in this build");
}

#endif

}  // namespace gp::runtime
