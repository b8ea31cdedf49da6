#include "core/blob.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <string>

#include "core/error.h"

#if defined(__x86_64__) && defined(__GNUC__)
#define GP_BLOB_SIMD 1
#include <immintrin.h>
#else
#define GP_BLOB_SIMD 0
#endif

namespace gp {
namespace {

// Integer thresholds of one BlobConfig, so the exact per-pixel test compares integer products.
// The S and H bounds are rounded outwards to 2^-20 and 2^-12 degree, so colours exactly on a
// bound are inside (the range is closed, as in the real-valued definition).
constexpr int kSatQ = 1 << 20;
constexpr int kHueQ = 1 << 12;

struct Thresholds {
  int v_lo, v_hi;      // on max(R,G,B) in 0..255
  int s_lo_q, s_hi_q;  // S in units of 1 / kSatQ
  int h_lo_q, h_hi_q;  // hue in units of 1 / kHueQ degree
  int min_mx;          // 1 when s_min > 0: black (max = 0, S defined as 0) is outside
  bool wrap;
};

Thresholds thresholds(const BlobConfig& c) {
  Thresholds t;
  t.v_lo = static_cast<int>(std::ceil(c.v_min * 255.0 - 1e-9));
  t.v_hi = static_cast<int>(std::floor(c.v_max * 255.0 + 1e-9));
  t.s_lo_q = static_cast<int>(std::floor(c.s_min * kSatQ + 1e-6));
  t.s_hi_q = static_cast<int>(std::ceil(c.s_max * kSatQ - 1e-6));
  t.h_lo_q = static_cast<int>(std::floor(c.h_min_deg * kHueQ + 1e-6));
  t.h_hi_q = static_cast<int>(std::ceil(c.h_max_deg * kHueQ - 1e-6));
  t.min_mx = t.s_lo_q > 0 ? 1 : 0;
  t.wrap = c.h_min_deg > c.h_max_deg;
  return t;
}

inline bool test_pixel(int r, int g, int b, const Thresholds& t) {
  const int mx = std::max(r, std::max(g, b));
  const int mn = std::min(r, std::min(g, b));
  const int d = mx - mn;
  // hue * d in degrees, from the hexcone sector of the maximal channel.
  int hd = (r == mx) ? 60 * (g - b) : (g == mx) ? 60 * (b - r) + 120 * d : 60 * (r - g) + 240 * d;
  if (hd < 0) hd += 360 * d;
  const int hq = kHueQ * hd;  // <= 360 * 255 * 4096 < 2^31
  const bool lo = hq >= t.h_lo_q * d;
  const bool hi = hq <= t.h_hi_q * d;
  const bool h_ok = t.wrap ? (lo || hi) : (lo && hi);
  return h_ok && mx >= t.v_lo && mx <= t.v_hi && mx >= t.min_mx && d * kSatQ >= t.s_lo_q * mx &&
         d * kSatQ <= t.s_hi_q * mx;
}

void test_pixels_scalar(const std::uint8_t* px, int n, const Thresholds& t, std::uint8_t* out) {
  for (int x = 0; x < n; ++x) out[x] = test_pixel(px[3 * x], px[3 * x + 1], px[3 * x + 2], t);
}

#if GP_BLOB_SIMD
#define GP_AVX2 __attribute__((target("avx2")))

struct CoarseBounds {
  __m256i s_lo, s_hi, h_lo, h_hi, k_hue, six;
  bool wrap;
};

GP_AVX2 inline __m256i ge_u16(__m256i a, __m256i b) { return _mm256_cmpeq_epi16(_mm256_max_epu16(a, b), a); }

// Coarse S test on 16 pixels in 16-bit lanes: d / mx within [s_lo, s_hi] / 256.
GP_AVX2 inline __m256i coarse_s(const CoarseBounds& cb, __m256i mx, __m256i d) {
  const __m256i d256 = _mm256_slli_epi16(d, 8);
  return _mm256_and_si256(ge_u16(d256, _mm256_mullo_epi16(cb.s_lo, mx)),
                          ge_u16(_mm256_mullo_epi16(cb.s_hi, mx), d256));
}

// Coarse hue test on 16 pixels in 16-bit lanes; rmax/gmax are masks of the maximal channel.
GP_AVX2 inline __m256i coarse_h(const CoarseBounds& cb, __m256i r, __m256i g, __m256i b, __m256i d,
                                __m256i rmax, __m256i gmax) {
  // hue * d / 60 in [0, 6d), per sector of the maximal channel.
  const __m256i h_r = _mm256_sub_epi16(g, b);
  const __m256i h_r6 =
      _mm256_blendv_epi8(h_r, _mm256_add_epi16(h_r, _mm256_mullo_epi16(d, cb.six)), _mm256_cmpgt_epi16(b, g));
  const __m256i h_g6 = _mm256_add_epi16(_mm256_sub_epi16(b, r), _mm256_add_epi16(d, d));
  const __m256i h_b6 = _mm256_add_epi16(_mm256_sub_epi16(r, g), _mm256_slli_epi16(d, 2));
  const __m256i h6 = _mm256_blendv_epi8(_mm256_blendv_epi8(h_b6, h_g6, gmax), h_r6, rmax);
  const __m256i hq = _mm256_mullo_epi16(h6, cb.k_hue);
  const __m256i lo = ge_u16(hq, _mm256_mullo_epi16(cb.h_lo, d));
  const __m256i hi = ge_u16(_mm256_mullo_epi16(cb.h_hi, d), hq);
  return cb.wrap ? _mm256_or_si256(lo, hi) : _mm256_and_si256(lo, hi);
}

// The same 16-byte shuffle mask in both lanes.
GP_AVX2 inline __m256i shuf(const std::array<signed char, 16>& m) {
  return _mm256_broadcastsi128_si256(_mm_loadu_si128(reinterpret_cast<const __m128i*>(m.data())));
}

GP_AVX2 inline __m256i load_two(const std::uint8_t* lo, const std::uint8_t* hi) {
  return _mm256_inserti128_si256(
      _mm256_castsi128_si256(_mm_loadu_si128(reinterpret_cast<const __m128i*>(lo))),
      _mm_loadu_si128(reinterpret_cast<const __m128i*>(hi)), 1);
}

// AVX2 prefilter, 32 pixels at a time (two 16-pixel halves, one per 128-bit lane, so the
// in-lane byte shuffles deinterleave RGB): a coarse version of the test whose bounds are
// rounded outwards (hue to 60/42 degree, S to 1/256), so it passes every pixel the exact test
// passes. Only pixels that pass it get the exact test: the result equals test_pixels_scalar.
GP_AVX2 void test_pixels_avx2(const std::uint8_t* px, int n, const Thresholds& t, const BlobConfig& c,
                              std::uint8_t* out) {
  constexpr int kHueK = 42;  // hue * d / 60 * 42 <= 6 * 255 * 42 < 2^16
  static constexpr std::array<signed char, 16> kRa = {0,  3,  6,  9,  12, 15, -1, -1,
                                                      -1, -1, -1, -1, -1, -1, -1, -1};
  static constexpr std::array<signed char, 16> kRb = {-1, -1, -1, -1, -1, -1, 2,  5,
                                                      8,  11, 14, -1, -1, -1, -1, -1};
  static constexpr std::array<signed char, 16> kRc = {-1, -1, -1, -1, -1, -1, -1, -1,
                                                      -1, -1, -1, 1,  4,  7,  10, 13};
  static constexpr std::array<signed char, 16> kGa = {1,  4,  7,  10, 13, -1, -1, -1,
                                                      -1, -1, -1, -1, -1, -1, -1, -1};
  static constexpr std::array<signed char, 16> kGb = {-1, -1, -1, -1, -1, 0,  3,  6,
                                                      9,  12, 15, -1, -1, -1, -1, -1};
  static constexpr std::array<signed char, 16> kGc = {-1, -1, -1, -1, -1, -1, -1, -1,
                                                      -1, -1, -1, 2,  5,  8,  11, 14};
  static constexpr std::array<signed char, 16> kBa = {2,  5,  8,  11, 14, -1, -1, -1,
                                                      -1, -1, -1, -1, -1, -1, -1, -1};
  static constexpr std::array<signed char, 16> kBb = {-1, -1, -1, -1, -1, 1,  4,  7,
                                                      10, 13, -1, -1, -1, -1, -1, -1};
  static constexpr std::array<signed char, 16> kBc = {-1, -1, -1, -1, -1, -1, -1, -1,
                                                      -1, -1, 0,  3,  6,  9,  12, 15};
  const __m256i sh_r_a = shuf(kRa), sh_r_b = shuf(kRb), sh_r_c = shuf(kRc);
  const __m256i sh_g_a = shuf(kGa), sh_g_b = shuf(kGb), sh_g_c = shuf(kGc);
  const __m256i sh_b_a = shuf(kBa), sh_b_b = shuf(kBb), sh_b_c = shuf(kBc);
  const __m256i v_lo = _mm256_set1_epi8(static_cast<char>(std::clamp(t.v_lo, 0, 255)));
  const __m256i v_hi = _mm256_set1_epi8(static_cast<char>(std::clamp(t.v_hi, 0, 255)));
  const CoarseBounds cb{_mm256_set1_epi16(static_cast<short>(std::floor(c.s_min * 256.0))),
                        _mm256_set1_epi16(static_cast<short>(std::ceil(c.s_max * 256.0))),
                        _mm256_set1_epi16(static_cast<short>(std::floor(c.h_min_deg * kHueK / 60.0))),
                        _mm256_set1_epi16(static_cast<short>(std::ceil(c.h_max_deg * kHueK / 60.0))),
                        _mm256_set1_epi16(kHueK),
                        _mm256_set1_epi16(6),
                        t.wrap};
  const __m256i zero = _mm256_setzero_si256();

  int x = 0;
  for (; x + 32 <= n; x += 32) {
    const std::uint8_t* p = px + 3 * x;
    const __m256i a = load_two(p, p + 48);
    const __m256i b = load_two(p + 16, p + 64);
    const __m256i cc = load_two(p + 32, p + 80);
    const __m256i r8 =
        _mm256_or_si256(_mm256_or_si256(_mm256_shuffle_epi8(a, sh_r_a), _mm256_shuffle_epi8(b, sh_r_b)),
                        _mm256_shuffle_epi8(cc, sh_r_c));
    const __m256i g8 =
        _mm256_or_si256(_mm256_or_si256(_mm256_shuffle_epi8(a, sh_g_a), _mm256_shuffle_epi8(b, sh_g_b)),
                        _mm256_shuffle_epi8(cc, sh_g_c));
    const __m256i b8 =
        _mm256_or_si256(_mm256_or_si256(_mm256_shuffle_epi8(a, sh_b_a), _mm256_shuffle_epi8(b, sh_b_b)),
                        _mm256_shuffle_epi8(cc, sh_b_c));
    const __m256i mx = _mm256_max_epu8(r8, _mm256_max_epu8(g8, b8));
    const __m256i mn = _mm256_min_epu8(r8, _mm256_min_epu8(g8, b8));
    const __m256i d = _mm256_sub_epi8(mx, mn);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + x), zero);
    const __m256i v_ok = _mm256_and_si256(_mm256_cmpeq_epi8(_mm256_max_epu8(mx, v_lo), mx),
                                          _mm256_cmpeq_epi8(_mm256_min_epu8(mx, v_hi), mx));
    const __m256i mx_lo = _mm256_unpacklo_epi8(mx, zero), mx_hi = _mm256_unpackhi_epi8(mx, zero);
    const __m256i d_lo = _mm256_unpacklo_epi8(d, zero), d_hi = _mm256_unpackhi_epi8(d, zero);
    __m256i cand =
        _mm256_and_si256(_mm256_packs_epi16(coarse_s(cb, mx_lo, d_lo), coarse_s(cb, mx_hi, d_hi)), v_ok);
    if (_mm256_movemask_epi8(cand) == 0) continue;
    const __m256i rmax = _mm256_cmpeq_epi8(r8, mx);
    const __m256i gmax = _mm256_cmpeq_epi8(g8, mx);
    const __m256i h_lo = coarse_h(cb, _mm256_unpacklo_epi8(r8, zero), _mm256_unpacklo_epi8(g8, zero),
                                  _mm256_unpacklo_epi8(b8, zero), d_lo, _mm256_unpacklo_epi8(rmax, rmax),
                                  _mm256_unpacklo_epi8(gmax, gmax));
    const __m256i h_hi = coarse_h(cb, _mm256_unpackhi_epi8(r8, zero), _mm256_unpackhi_epi8(g8, zero),
                                  _mm256_unpackhi_epi8(b8, zero), d_hi, _mm256_unpackhi_epi8(rmax, rmax),
                                  _mm256_unpackhi_epi8(gmax, gmax));
    cand = _mm256_and_si256(cand, _mm256_packs_epi16(h_lo, h_hi));
    unsigned bits = static_cast<unsigned>(_mm256_movemask_epi8(cand));
    while (bits != 0) {
      const int i = __builtin_ctz(bits);
      bits &= bits - 1;
      out[x + i] = test_pixel(p[3 * i], p[3 * i + 1], p[3 * i + 2], t);
    }
  }
  test_pixels_scalar(px + 3 * x, n - x, t, out + x);
}

bool cpu_has_simd() {
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
}
#else
bool cpu_has_simd() { return false; }
#endif

void test_pixels(const std::uint8_t* px, int n, const Thresholds& t, const BlobConfig& c, bool simd,
                 std::uint8_t* out) {
#if GP_BLOB_SIMD
  if (simd) {
    test_pixels_avx2(px, n, t, c, out);
    return;
  }
#endif
  (void)c;
  (void)simd;
  test_pixels_scalar(px, n, t, out);
}

void validate(const BlobConfig& c) {
  auto unit = [](double v) { return std::isfinite(v) && v >= 0.0 && v <= 1.0; };
  auto deg = [](double v) { return std::isfinite(v) && v >= 0.0 && v <= 360.0; };
  if (!unit(c.s_min) || !unit(c.s_max) || !unit(c.v_min) || !unit(c.v_max) || c.s_min > c.s_max ||
      c.v_min > c.v_max) {
    throw UserError("blob config: S and V bounds must satisfy 0 <= min <= max <= 1, got S [" +
                    std::to_string(c.s_min) + ", " + std::to_string(c.s_max) + "], V [" +
                    std::to_string(c.v_min) + ", " + std::to_string(c.v_max) + "]");
  }
  if (!deg(c.h_min_deg) || !deg(c.h_max_deg)) {
    throw UserError("blob config: hue bounds must be in [0, 360] degrees, got [" +
                    std::to_string(c.h_min_deg) + ", " + std::to_string(c.h_max_deg) + "]");
  }
  if (c.connectivity != 4 && c.connectivity != 8) {
    throw UserError("blob config: connectivity must be 4 or 8, got " + std::to_string(c.connectivity));
  }
  if (c.min_area < 1)
    throw UserError("blob config: min_area must be >= 1, got " + std::to_string(c.min_area));
}

}  // namespace

bool in_hsv_range(std::uint8_t r, std::uint8_t g, std::uint8_t b, const BlobConfig& config) {
  return test_pixel(r, g, b, thresholds(config));
}

std::vector<std::uint8_t> hsv_mask(ConstImageView image, const BlobConfig& config, bool allow_simd) {
  validate(config);
  const Thresholds t = thresholds(config);
  const bool simd = allow_simd && cpu_has_simd();
  std::vector<std::uint8_t> out(static_cast<std::size_t>(std::max(0, image.width)) *
                                std::max(0, image.height));
  for (int y = 0; y < image.height; ++y) {
    test_pixels(image.pixel(0, y), image.width, t, config, simd,
                out.data() + static_cast<std::size_t>(y) * image.width);
  }
  return out;
}

BlobDetector::BlobDetector(BlobConfig config, bool allow_simd)
    : config_(config), simd_(allow_simd && cpu_has_simd()) {
  validate(config_);
}

std::optional<Blob> BlobDetector::detect(ConstImageView image) {
  if (image.data == nullptr || image.width <= 0 || image.height <= 0) return std::nullopt;
  const Thresholds t = thresholds(config_);
  const int w = image.width;
  // 8-connectivity joins runs that touch diagonally: widen the overlap test by one pixel.
  const int slack = config_.connectivity == 8 ? 1 : 0;
  mask_.assign(static_cast<std::size_t>(w) + 8, 0);
  runs_.clear();

  auto find = [this](int i) {
    while (runs_[i].parent != i) {
      runs_[i].parent = runs_[runs_[i].parent].parent;
      i = runs_[i].parent;
    }
    return i;
  };

  std::size_t prev_begin = 0, prev_end = 0;
  for (int y = 0; y < image.height; ++y) {
    const std::uint8_t* px = image.pixel(0, y);
    std::uint8_t* m = mask_.data();
    test_pixels(px, w, t, config_, simd_, m);

    const std::size_t cur_begin = runs_.size();
    int x = 0;
    while (x < w) {
      // Skip 8 background pixels at a time (mask_ is padded with zeros past w).
      std::uint64_t word;
      std::memcpy(&word, m + x, 8);
      if (word == 0) {
        x += 8;
        continue;
      }
      if (!m[x]) {
        ++x;
        continue;
      }
      const int start = x;
      while (x < w && m[x]) ++x;
      runs_.push_back({y, start, x, static_cast<int>(runs_.size())});
    }
    // Join each new run with the previous row's runs it touches (both lists are sorted).
    std::size_t p = prev_begin;
    for (std::size_t c = cur_begin; c < runs_.size(); ++c) {
      const int cs = runs_[c].start - slack, ce = runs_[c].end + slack;
      while (p < prev_end && runs_[p].end <= cs) ++p;
      for (std::size_t q = p; q < prev_end && runs_[q].start < ce; ++q) {
        const int a = find(static_cast<int>(q)), b = find(static_cast<int>(c));
        if (a != b) runs_[std::max(a, b)].parent = std::min(a, b);
      }
    }
    prev_begin = cur_begin;
    prev_end = runs_.size();
  }
  if (runs_.empty()) return std::nullopt;

  stats_.assign(runs_.size(), Stats{0, 0.0, 0.0, 0, 0, 0, 0});
  for (std::size_t i = 0; i < runs_.size(); ++i) {
    const Run& r = runs_[i];
    Stats& s = stats_[find(static_cast<int>(i))];
    const int len = r.end - r.start;
    if (s.area == 0) {
      s.x0 = r.start;
      s.x1 = r.end;
      s.y0 = r.row;
      s.y1 = r.row + 1;
    } else {
      s.x0 = std::min(s.x0, r.start);
      s.x1 = std::max(s.x1, r.end);
      s.y0 = std::min(s.y0, r.row);
      s.y1 = std::max(s.y1, r.row + 1);
    }
    s.area += len;
    s.sum_x += 0.5 * len * (static_cast<double>(r.start) + r.end);
    s.sum_y += len * (r.row + 0.5);
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i < stats_.size(); ++i) {
    if (stats_[i].area > stats_[best].area) best = i;
  }
  const Stats& s = stats_[best];
  if (s.area < config_.min_area) return std::nullopt;
  Blob blob;
  blob.area = static_cast<int>(s.area);
  blob.centroid = {s.sum_x / s.area, s.sum_y / s.area};
  blob.x0 = s.x0;
  blob.y0 = s.y0;
  blob.x1 = s.x1;
  blob.y1 = s.y1;
  return blob;
}

std::optional<Blob> detect_blob(ConstImageView image, const BlobConfig& config) {
  BlobDetector detector(config);
  return detector.detect(image);
}

}  // namespace gp
