#pragma once
// A bf16 linear layer y = x W^T + b whose weight is packed once, at construction, into the
// layout the CPU's AMX tiles read (VNNI pairs, column blocks), and whose bias, activation and
// residual addition run in the epilogue of the matrix product, on its float32 accumulators.
//
// Why: `at::linear` in bf16 hands oneDNN a plain [N, K] weight, which oneDNN re-lays out on every
// call; in a streaming step each weight is used once per frame, so that copy is a large part of
// the step (docs/performance.md, "bf16 on the CPU"). The matrix products run on the AMX
// brgemm micro-kernel that libtorch exports (at::native::cpublas::brgemm), threaded over
// output tiles with the intra-op thread count (at::get_num_threads()).
//
// Shapes: weight [N, K], bias [N] (or undefined), any floating dtype (copied to bf16); x [..., K]
// bf16 on the CPU, any leading shape, last dimension contiguous with rows densely strided
// (x.view({-1, K}) must work) -> [..., N] bf16.
// Numerics: float32 accumulation over K, bias added in float32, one rounding to bf16 at the end
// (at::linear rounds the same product once too; with `forward_add_`, the residual sum is rounded
// once instead of twice). kSilu is x * sigmoid(x) with a polynomial exp (relative error < 2e-7
// before the bf16 rounding); kGelu uses an erf with absolute error < 1.5e-7.
//
// Availability: supported() is true on a CPU with AMX-BF16 and AVX512-BF16 when libtorch's
// micro-kernel can pack bf16; elsewhere callers keep using at::linear (FastClipVision does).
// Thread-safety: a constructed PackedLinear is immutable; forward calls may run concurrently
// (each call uses the intra-op thread pool; do not call from inside an at::parallel_for region).

#include <torch/torch.h>

#include <cstdint>

namespace gp::model {

class PackedLinear {
 public:
  enum class Epilogue { kNone, kSilu, kGelu };  // kGelu: the exact (erf) GELU

  // True where the packed path runs: CPU, bf16, AMX-BF16 + AVX512-BF16, libtorch can pack.
  static bool supported();

  PackedLinear() = default;
  // weight [N, K] with K even, bias [N] or undefined. Misuse (!supported(), odd K, an x of another
  // dtype, device or width) is an internal check (GP_CHECK: aborts with the reason).
  PackedLinear(const torch::Tensor& weight, const torch::Tensor& bias);

  bool defined() const { return n_ > 0; }
  std::int64_t in_features() const { return k_; }
  std::int64_t out_features() const { return n_; }

  // [..., K] bf16 -> [..., N] bf16: act(x W^T + b).
  torch::Tensor forward(const torch::Tensor& x, Epilogue epilogue = Epilogue::kNone) const;
  // residual [..., N] bf16, contiguous, same leading shape as x: residual += x W^T + b.
  void forward_add_(const torch::Tensor& x, torch::Tensor& residual) const;
  // A ConvTranspose2d(kernel 2, stride 2) on channels-last pixels: x [B*H*W, K] (rows in (b, y, x)
  // order) -> [B, 2H, 2W, C] bf16 channels-last, C = N / 4 (a multiple of 16), where weight row
  // (i*2 + j)*C + c holds the kernel tap (i, j) of output channel c (the 2x2 pixel shuffle is
  // done by the epilogue's stores).
  torch::Tensor forward_upsample2x(const torch::Tensor& x, std::int64_t batch, std::int64_t height,
                                   std::int64_t width, Epilogue epilogue) const;

  // Where the epilogue stores (public only for the implementation's helpers): row-major with row
  // stride `ld`, or, with h > 0, the 2x2 pixel shuffle into [B, 2h, 2w, channels].
  struct Output {
    std::uint16_t* base;
    std::int64_t ld = 0;
    std::int64_t h = 0, w = 0, channels = 0;
  };

 private:
  void check_input(const torch::Tensor& x) const;
  void run(const torch::Tensor& x, const Output& out, bool accumulate, Epilogue epilogue) const;

  std::int64_t k_ = 0, n_ = 0;
  std::int64_t block_ = 64;  // output columns per packed block (the last may be narrower)
  torch::Tensor packed_;     // bf16, blocks of [K/2, padded block, 2] one after the other
  torch::Tensor bias_;       // float32 [N] (zeros when the layer has none)
};

}  // namespace gp::model
