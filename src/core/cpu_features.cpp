#include "core/cpu_features.h"

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif

#include <cstdint>

namespace gp {
namespace {

#if defined(__x86_64__) || defined(__i386__)
std::uint64_t xgetbv0() {
  std::uint32_t lo = 0, hi = 0;
  __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
  return (static_cast<std::uint64_t>(hi) << 32) | lo;
}

CpuFeatures detect() {
  CpuFeatures f;
  unsigned a = 0, b = 0, c = 0, d = 0;
  if (!__get_cpuid(1, &a, &b, &c, &d)) return f;
  const bool osxsave = (c >> 27) & 1u;
  if (!osxsave) return f;
  const std::uint64_t xcr0 = xgetbv0();
  const bool avx512_state = (xcr0 & 0xE6) == 0xE6;  // SSE, AVX, opmask, ZMM_Hi256, Hi16_ZMM
  const bool tile_state = (xcr0 & (3ull << 17)) == (3ull << 17);
  if (__get_cpuid_max(0, nullptr) < 7) return f;
  __cpuid_count(7, 0, a, b, c, d);
  f.avx512f = avx512_state && ((b >> 16) & 1u);
  f.amx_bf16 = tile_state && ((d >> 22) & 1u);
  f.amx_tile = tile_state && ((d >> 24) & 1u);
  f.amx_int8 = tile_state && ((d >> 25) & 1u);
  __cpuid_count(7, 1, a, b, c, d);
  f.avx512_bf16 = f.avx512f && ((a >> 5) & 1u);
  f.amx_bf16 = f.amx_bf16 && f.amx_tile;
  f.amx_int8 = f.amx_int8 && f.amx_tile;
  return f;
}
#else
CpuFeatures detect() { return {}; }
#endif

}  // namespace

std::string CpuFeatures::bf16_unit() const {
  if (amx_bf16) return "amx_bf16";
  if (avx512_bf16) return "avx512_bf16";
  return "none";
}

const CpuFeatures& cpu_features() {
  static const CpuFeatures features = detect();
  return features;
}

}  // namespace gp
