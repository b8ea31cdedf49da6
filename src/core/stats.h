#pragma once
// Statistics used by the paper's evaluation (sec:result, app:robustness): binomial success
// rates with Wilson score intervals, the two-sided Fisher exact test on a 2x2 table, the
// headroom-normalised gain, the Jensen-Shannon divergence of two (attention) maps, the median,
// and the Mann-Whitney U test of two samples (analysis/cues.h sets cue error against success).
//
// Units: rates and interval bounds are proportions in [0, 1] (multiply by 100 for percent).
// All functions are pure and thread-safe. Bad arguments (negative counts, successes > n,
// maps of different sizes, negative or all-zero maps) throw gp::UserError naming the value.

#include <cstdint>
#include <span>
#include <vector>

namespace gp::stats {

// z of the two-sided 95% normal interval: Phi^-1(0.975).
inline constexpr double kZ95 = 1.959963984540054;

struct Interval {
  double low = 0.0;
  double high = 0.0;
};

// successes / n as a proportion; n must be > 0.
double rate(std::int64_t successes, std::int64_t n);

// Wilson score interval for a binomial proportion (Wilson 1927), with z = kZ95 for 95%.
// n = 0 throws. 26/50 gives [0.3851, 0.6520] (tab:cue_ablation).
Interval wilson_interval(std::int64_t successes, std::int64_t n, double z = kZ95);

// Two-sided Fisher exact test of the 2x2 table
//            success     failure
//   group 1  s1          n1 - s1
//   group 2  s2          n2 - s2
// conditioning on all margins. The p-value is the sum of the hypergeometric probabilities of
// every table with the same margins whose probability is <= that of the observed table, with a
// relative tolerance of 1e-7 on the comparison (as R's fisher.test does), so that tables tied
// with the observed one in exact arithmetic are counted despite rounding. Returns 1 when either
// margin makes the table degenerate (e.g. no successes at all).
// 19/50 vs 6/50 gives p = 0.0048 (sec:result:ablation reports 0.005).
double fisher_exact_two_sided(std::int64_t s1, std::int64_t n1, std::int64_t s2, std::int64_t n2);

// Headroom-normalised gain (tab:main_results): (rate - baseline) / (1 - baseline), proportions.
// The fraction of the baseline's failures that the method removes. NaN when baseline == 1.
double headroom_gain(double rate_method, double rate_baseline);

// Pooled counts over several tasks (the paper's "pooled" rows): sums of successes and trials.
struct Counts {
  std::int64_t successes = 0;
  std::int64_t n = 0;
};
Counts pooled(std::span<const Counts> parts);

enum class LogBase {
  kNatural,  // nats; the divergence lies in [0, ln 2]
  kTwo,      // bits; the divergence lies in [0, 1]
};

// Jensen-Shannon divergence JSD(P||Q) = (KL(P||M) + KL(Q||M)) / 2 with M = (P + Q) / 2, of two
// non-negative maps of equal size (e.g. 16x16 attention maps flattened row-major). Each map is
// first normalised to sum 1; zero entries contribute 0 (0 log 0 = 0). This is the divergence,
// not its square root (scipy.spatial.distance.jensenshannon returns the square root, in nats
// by default). The paper does not state its base; kNatural is this project's default.
double js_divergence(std::span<const double> p, std::span<const double> q, LogBase base = LogBase::kNatural);
double js_divergence(std::span<const float> p, std::span<const float> q, LogBase base = LogBase::kNatural);

// Median of the values (the mean of the middle two for an even count); NaN when there are none.
double median(std::vector<double> values);

// Mann-Whitney U test of samples a and b (no distribution assumed): u counts the pairs (x in a,
// y in b) with x > y, ties a half; auc = u / (|a| |b|), the probability that a value of a exceeds
// one of b. p: two-sided, normal approximation with the tie correction and a continuity
// correction of 1/2 (scipy.stats.mannwhitneyu(a, b, method="asymptotic"), its default
// use_continuity=True); 1 when every value is tied. An empty sample or a non-finite value
// throws gp::UserError.
struct MannWhitney {
  double u = 0.0;
  double auc = 0.5;
  double p_two_sided = 1.0;
};
MannWhitney mann_whitney(std::span<const double> a, std::span<const double> b);

}  // namespace gp::stats
