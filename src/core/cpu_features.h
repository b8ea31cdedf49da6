#pragma once
// What the CPU this process runs on offers for reduced-precision matrix work, read once from
// CPUID and the OS-enabled state (XGETBV), on x86-64; every field is false elsewhere.
//
//   avx512_bf16: AVX512-BF16 (VDPBF16PS), with AVX-512 state enabled by the OS
//   amx_bf16:    AMX-BF16 tiles, with the tile state enabled by the OS (XCR0 bits 17-18);
//                Linux also needs a per-process permission request, which oneDNN makes itself
//
// `fast_bf16()` says whether a bf16 matrix product beats fp32 here (either of the two), which is
// the rule the CPU inference paths use to pick bf16 by default (docs/performance.md).
// Thread-safe: the answer is computed once, on first use.

#include <string>

namespace gp {

struct CpuFeatures {
  bool avx512f = false;
  bool avx512_bf16 = false;
  bool amx_tile = false;
  bool amx_bf16 = false;
  bool amx_int8 = false;

  bool fast_bf16() const { return avx512_bf16 || amx_bf16; }
  // "amx_bf16", "avx512_bf16" or "none": the best bf16 matrix unit found.
  std::string bf16_unit() const;
};

const CpuFeatures& cpu_features();

}  // namespace gp
