#include "model/packed_linear.h"

#include <ATen/Parallel.h>
#include <ATen/native/CPUBlas.h>
// GCC 12 reports the intrinsics' deliberately undefined pass-through operands as uninitialised.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#include <omp.h>

#include <algorithm>
#include <vector>

#include "core/cpu_features.h"
#include "core/error.h"

namespace gp::model {
namespace {

constexpr std::int64_t kLanes = 16;     // float32 lanes of a zmm register; AMX tiles are 16 columns wide
constexpr std::int64_t kMaxRows = 256;  // rows of x per tile: a 256 x K slice of x stays in L2

std::int64_t round_up(std::int64_t v, std::int64_t m) { return (v + m - 1) / m * m; }

constexpr __mmask16 kAll = 0xFFFF;

#define GP_AVX512_BF16 __attribute__((target("avx512f,avx512bw,avx512vl,avx512bf16")))

GP_AVX512_BF16 inline __m512 exp_ps(__m512 x) {
  // exp(x) = 2^n * exp(r), r = x - n ln2 in [-ln2/2, ln2/2]; degree-6 Taylor polynomial.
  x = _mm512_min_ps(_mm512_max_ps(x, _mm512_set1_ps(-87.0f)), _mm512_set1_ps(88.0f));
  const __m512 n = _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(1.44269504088896341f)),
                                        _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m512 r = _mm512_fnmadd_ps(n, _mm512_set1_ps(0.693359375f), x);
  r = _mm512_fnmadd_ps(n, _mm512_set1_ps(-2.12194440e-4f), r);
  __m512 p = _mm512_set1_ps(1.0f / 720);
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 120));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 24));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 6));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(0.5f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f));
  return _mm512_scalef_ps(p, n);
}

GP_AVX512_BF16 inline __m512 load_bf16(const std::uint16_t* p, __mmask16 mask) {
  const __m512i v = _mm512_cvtepu16_epi32(_mm256_maskz_loadu_epi16(mask, p));
  return _mm512_castsi512_ps(_mm512_slli_epi32(v, 16));
}

GP_AVX512_BF16 inline void store_bf16(std::uint16_t* p, __m512 v, __mmask16 mask) {
  _mm256_mask_storeu_epi16(p, mask, reinterpret_cast<__m256i>(_mm512_cvtneps_pbh(v)));
}

// gelu(x) = x/2 (1 + erf(x / sqrt 2)); erf by Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7).
GP_AVX512_BF16 inline __m512 gelu_ps(__m512 x) {
  const __m512 z = _mm512_mul_ps(_mm512_abs_ps(x), _mm512_set1_ps(0.70710678118654752f));
  const __m512 t = _mm512_div_ps(_mm512_set1_ps(1.0f),
                                 _mm512_fmadd_ps(z, _mm512_set1_ps(0.3275911f), _mm512_set1_ps(1.0f)));
  __m512 p = _mm512_set1_ps(1.061405429f);
  p = _mm512_fmadd_ps(p, t, _mm512_set1_ps(-1.453152027f));
  p = _mm512_fmadd_ps(p, t, _mm512_set1_ps(1.421413741f));
  p = _mm512_fmadd_ps(p, t, _mm512_set1_ps(-0.284496736f));
  p = _mm512_fmadd_ps(p, t, _mm512_set1_ps(0.254829592f));
  p = _mm512_mul_ps(p, t);
  const __m512 e = exp_ps(_mm512_sub_ps(_mm512_setzero_ps(), _mm512_mul_ps(z, z)));
  __m512 erf = _mm512_fnmadd_ps(p, e, _mm512_set1_ps(1.0f));  // erf(|x| / sqrt 2)
  erf = _mm512_mask_sub_ps(erf, _mm512_cmp_ps_mask(x, _mm512_setzero_ps(), _CMP_LT_OQ), _mm512_setzero_ps(),
                           erf);
  return _mm512_mul_ps(_mm512_mul_ps(x, _mm512_set1_ps(0.5f)), _mm512_add_ps(erf, _mm512_set1_ps(1.0f)));
}

// Where output row `m` (of the whole product), columns n0.. go.
GP_AVX512_BF16 inline std::uint16_t* destination(const PackedLinear::Output& out, std::int64_t m,
                                                 std::int64_t n0) {
  if (out.h == 0) return out.base + m * out.ld + n0;
  const std::int64_t hw = out.h * out.w, b = m / hw, y = (m % hw) / out.w, x = m % out.w;
  const std::int64_t g = n0 / out.channels, i = g / 2, j = g % 2;
  return out.base +
         (((b * 2 * out.h + 2 * y + i) * 2 * out.w + 2 * x + j) * out.channels + n0 % out.channels);
}

// out(r0 + m, n0 + c) = act(acc[m, c] + bias[c]) or out += acc + bias, for m < rows, c < cols.
GP_AVX512_BF16 void apply_epilogue(const float* acc, std::int64_t ldacc, const float* bias, std::int64_t r0,
                                   std::int64_t rows, std::int64_t n0, std::int64_t cols,
                                   const PackedLinear::Output& out, bool accumulate,
                                   PackedLinear::Epilogue act) {
  for (std::int64_t m = 0; m < rows; ++m) {
    const float* a = acc + m * ldacc;
    for (std::int64_t c = 0; c < cols; c += kLanes) {
      std::uint16_t* o = destination(out, r0 + m, n0 + c);
      const auto left = cols - c;
      const __mmask16 mask = left >= kLanes ? kAll : static_cast<__mmask16>((1u << left) - 1u);
      __m512 v = _mm512_add_ps(_mm512_maskz_loadu_ps(mask, a + c), _mm512_maskz_loadu_ps(mask, bias + c));
      if (act == PackedLinear::Epilogue::kSilu) {
        const __m512 e = exp_ps(_mm512_sub_ps(_mm512_setzero_ps(), v));
        v = _mm512_div_ps(v, _mm512_add_ps(_mm512_set1_ps(1.0f), e));
      } else if (act == PackedLinear::Epilogue::kGelu) {
        v = gelu_ps(v);
      }
      if (accumulate) v = _mm512_add_ps(v, load_bf16(o, mask));
      store_bf16(o, v, mask);
    }
  }
}

}  // namespace

bool PackedLinear::supported() {
  static const bool ok = [] {
    const auto& f = cpu_features();
    return f.amx_bf16 && f.avx512_bf16 && at::native::cpublas::could_pack(at::kBFloat16);
  }();
  return ok;
}

PackedLinear::PackedLinear(const torch::Tensor& weight, const torch::Tensor& bias) {
  GP_CHECK(supported(), "PackedLinear needs a CPU with AMX-BF16 and AVX512-BF16");
  GP_CHECK(weight.dim() == 2, "PackedLinear: weight must be [N, K]");
  n_ = weight.size(0);
  k_ = weight.size(1);
  GP_CHECK(k_ % 2 == 0 && n_ > 0, "PackedLinear: K must be even and N positive");
  torch::NoGradGuard no_grad;
  const auto wt = weight.detach().to(torch::kCPU, torch::kBFloat16).t().contiguous();  // [K, N]
  const std::int64_t full = n_ / block_, rest = n_ % block_;
  const std::int64_t rest_padded = round_up(rest, kLanes);
  packed_ = torch::empty({k_ * (full * block_ + rest_padded)}, torch::kBFloat16);
  auto* dst = packed_.data_ptr<at::BFloat16>();
  const auto* src = wt.data_ptr<at::BFloat16>();
  for (std::int64_t j = 0; j < full; ++j) {
    at::native::cpublas::pack(k_, block_, n_, block_, at::kBFloat16, at::kBFloat16, src + j * block_,
                              dst + j * k_ * block_);
  }
  if (rest > 0) {
    auto tail = torch::zeros({k_, rest_padded}, torch::kBFloat16);
    tail.narrow(1, 0, rest).copy_(wt.narrow(1, full * block_, rest));
    at::native::cpublas::pack(k_, rest_padded, rest_padded, rest_padded, at::kBFloat16, at::kBFloat16,
                              tail.data_ptr<at::BFloat16>(), dst + full * k_ * block_);
  }
  bias_ = bias.defined() ? bias.detach().to(torch::kCPU, torch::kFloat32).contiguous()
                         : torch::zeros({n_}, torch::kFloat32);
  GP_CHECK(bias_.numel() == n_, "PackedLinear: bias must have N elements");
}

void PackedLinear::check_input(const torch::Tensor& x) const {
  GP_CHECK(defined(), "PackedLinear: not constructed");
  GP_CHECK(x.device().is_cpu() && x.scalar_type() == torch::kBFloat16 && x.dim() >= 1 && x.size(-1) == k_,
           "PackedLinear: x must be CPU bf16 [..., K]");
}

void PackedLinear::run(const torch::Tensor& x, const Output& out, bool accumulate, Epilogue epilogue) const {
  const auto x2 = x.reshape({-1, k_});
  GP_CHECK(x2.stride(1) == 1, "PackedLinear: x's last dimension must be contiguous");
  const std::int64_t rows = x2.size(0), ldx = x2.stride(0);
  if (rows == 0) return;
  const auto* xp = x2.data_ptr<at::BFloat16>();
  const auto* wp = packed_.data_ptr<at::BFloat16>();
  const float* bp = bias_.data_ptr<float>();
  const std::int64_t blocks = (n_ + block_ - 1) / block_;
  const std::int64_t chunks = (rows + kMaxRows - 1) / kMaxRows;
  const std::int64_t chunk_rows = round_up((rows + chunks - 1) / chunks, kLanes);
  const std::int64_t tiles = chunks * blocks;
  const int threads =
      at::in_parallel_region() ? 1 : static_cast<int>(std::min<std::int64_t>(at::get_num_threads(), tiles));

#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
    const std::int64_t begin = tiles * t / nt, end = tiles * (t + 1) / nt;
    std::vector<float> acc(static_cast<std::size_t>(chunk_rows * block_));
    for (std::int64_t tile = begin; tile < end; ++tile) {
      const std::int64_t c = tile / blocks, j = tile % blocks;
      const std::int64_t r0 = c * chunk_rows, nr = std::min(chunk_rows, rows - r0);
      if (nr <= 0) continue;
      const std::int64_t cols = std::min(block_, n_ - j * block_);
      const std::int64_t width = j * block_ + block_ <= n_ ? block_ : round_up(cols, kLanes);
      at::native::cpublas::brgemm(nr, width, k_, ldx, width, width, false, xp + r0 * ldx,
                                  wp + j * k_ * block_, acc.data(), true);
      apply_epilogue(acc.data(), width, bp + j * block_, r0, nr, j * block_, cols, out, accumulate, epilogue);
    }
    at::native::cpublas::brgemm_release(true);
  }
}

torch::Tensor PackedLinear::forward(const torch::Tensor& x, Epilogue epilogue) const {
  check_input(x);
  auto sizes = x.sizes().vec();
  sizes.back() = n_;
  auto y = torch::empty(sizes, x.options());
  run(x, Output{reinterpret_cast<std::uint16_t*>(y.data_ptr<at::BFloat16>()), n_}, false, epilogue);
  return y;
}

torch::Tensor PackedLinear::forward_upsample2x(const torch::Tensor& x, std::int64_t batch,
                                               std::int64_t height, std::int64_t width,
                                               Epilogue epilogue) const {
  check_input(x);
  const std::int64_t channels = n_ / 4;
  GP_CHECK(n_ % 4 == 0 && channels % kLanes == 0, "PackedLinear: upsample2x needs N = 4 x a multiple of 16");
  GP_CHECK(x.numel() == batch * height * width * k_, "PackedLinear: upsample2x: x must be [B*H*W, K]");
  auto y = torch::empty({batch, 2 * height, 2 * width, channels}, x.options());
  run(x, Output{reinterpret_cast<std::uint16_t*>(y.data_ptr<at::BFloat16>()), 0, height, width, channels},
      false, epilogue);
  return y;
}

void PackedLinear::forward_add_(const torch::Tensor& x, torch::Tensor& residual) const {
  check_input(x);
  GP_CHECK(residual.is_contiguous() && residual.scalar_type() == torch::kBFloat16 &&
               residual.numel() == x.numel() / k_ * n_,
           "PackedLinear: the residual must be contiguous bf16 [..., N] with x's leading shape");
  run(x, Output{reinterpret_cast<std::uint16_t*>(residual.data_ptr<at::BFloat16>()), n_}, true,
      Epilogue::kNone);
}

}  // namespace gp::model
