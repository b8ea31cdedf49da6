#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "core/stats.h"

namespace gp::stats {
namespace {

// Percent rounded to one decimal, as the paper prints intervals.
double pct1(double proportion) { return std::round(proportion * 1000.0) / 10.0; }

TEST(Wilson, ReproducesCueAblationTable) {
  // tab:cue_ablation: 50 rollouts each.
  struct Row {
    int successes;
    double low, high;
  };
  const Row rows[] = {{26, 38.5, 65.2}, {19, 25.9, 51.8}, {6, 5.6, 23.8}, {5, 4.3, 21.4}, {7, 7.0, 26.2}};
  for (const Row& r : rows) {
    const Interval ci = wilson_interval(r.successes, 50);
    EXPECT_DOUBLE_EQ(pct1(ci.low), r.low) << r.successes << "/50";
    EXPECT_DOUBLE_EQ(pct1(ci.high), r.high) << r.successes << "/50";
  }
}

TEST(Wilson, ReproducesDetectorCheck) {
  // app:cue_baselines: 94.5% of 200 frames, [90.4, 96.9].
  const Interval ci = wilson_interval(189, 200);
  EXPECT_DOUBLE_EQ(pct1(ci.low), 90.4);
  EXPECT_DOUBLE_EQ(pct1(ci.high), 96.9);
}

TEST(Wilson, EdgesStayInUnitIntervalAndContainRate) {
  const Interval zero = wilson_interval(0, 20);
  EXPECT_DOUBLE_EQ(zero.low, 0.0);
  EXPECT_NEAR(zero.high, 0.1611, 1e-4);
  const Interval all = wilson_interval(20, 20);
  EXPECT_NEAR(all.low, 1.0 - 0.1611, 1e-4);
  EXPECT_DOUBLE_EQ(all.high, 1.0);
  for (int s = 0; s <= 13; ++s) {
    const Interval ci = wilson_interval(s, 13);
    EXPECT_LE(ci.low, s / 13.0);
    EXPECT_GE(ci.high, s / 13.0);
  }
  EXPECT_THROW(wilson_interval(3, 0), UserError);
  EXPECT_THROW(wilson_interval(6, 5), UserError);
  EXPECT_THROW(wilson_interval(-1, 5), UserError);
}

TEST(Fisher, ReproducesPaperPValues) {
  // sec:result:ablation: Kalman 19/50 vs current-position 6/50, p = 0.005.
  EXPECT_NEAR(fisher_exact_two_sided(19, 50, 6, 50), 0.004951448014685407, 1e-12);
  // app:robustness: distractors 34/50 vs 20/50 (p = 0.009); no backdrop 33/50 vs 11/50 (2e-5).
  EXPECT_NEAR(fisher_exact_two_sided(34, 50, 20, 50), 0.008754651334887873, 1e-12);
  EXPECT_NEAR(fisher_exact_two_sided(33, 50, 11, 50), 1.7197626049540596e-05, 1e-15);
  EXPECT_EQ(std::round(fisher_exact_two_sided(19, 50, 6, 50) * 1000) / 1000, 0.005);
  EXPECT_EQ(std::round(fisher_exact_two_sided(34, 50, 20, 50) * 1000) / 1000, 0.009);
  EXPECT_EQ(std::round(fisher_exact_two_sided(33, 50, 11, 50) * 1e5) / 1e5, 2e-5);
}

TEST(Fisher, SymmetricAndCountsTiedTables) {
  EXPECT_DOUBLE_EQ(fisher_exact_two_sided(6, 50, 19, 50), fisher_exact_two_sided(19, 50, 6, 50));
  // Equal rates: every table is at most as likely as the mode; p = 1.
  EXPECT_NEAR(fisher_exact_two_sided(21, 50, 22, 50), 1.0, 1e-12);
  EXPECT_NEAR(fisher_exact_two_sided(10, 20, 10, 20), 1.0, 1e-12);
  // Symmetric margins: tables x and k - x are tied exactly; both tails must be counted.
  // 3/10 vs 7/10: p = 2 * P(X <= 3) = 0.17890 (exact: 0.1788954...).
  EXPECT_NEAR(fisher_exact_two_sided(3, 10, 7, 10), 0.17889540799757517, 1e-12);
  // Degenerate margins.
  EXPECT_DOUBLE_EQ(fisher_exact_two_sided(0, 10, 0, 12), 1.0);
  EXPECT_DOUBLE_EQ(fisher_exact_two_sided(10, 10, 12, 12), 1.0);
  EXPECT_THROW(fisher_exact_two_sided(11, 10, 1, 10), UserError);
}

TEST(Headroom, MatchesMainResults) {
  // tab:main_results, Delta_norm of gaze-prompt over vanilla, in percent (rounded).
  EXPECT_EQ(std::lround(100 * headroom_gain(0.72, 0.38)), 55);
  EXPECT_EQ(std::lround(100 * headroom_gain(0.52, 0.30)), 31);
  EXPECT_EQ(std::lround(100 * headroom_gain(0.44, 0.16)), 33);
  EXPECT_EQ(std::lround(100 * headroom_gain(0.44, 0.42)), 3);
  EXPECT_EQ(std::lround(100 * headroom_gain(0.72, 0.18)), 66);
  EXPECT_EQ(std::lround(100 * headroom_gain(0.52, 0.14)), 44);
  EXPECT_LT(headroom_gain(0.2, 0.4), 0.0);
  EXPECT_TRUE(std::isnan(headroom_gain(1.0, 1.0)));
}

TEST(Pooled, SumsCounts) {
  const std::vector<Counts> parts = {{19, 50}, {15, 50}, {8, 50}, {21, 50}, {9, 50}, {7, 50}};
  const Counts all = pooled(parts);
  EXPECT_EQ(all.successes, 79);
  EXPECT_EQ(all.n, 300);
  EXPECT_NEAR(100 * rate(all.successes, all.n), 26.3, 0.05);  // tab:main_results average
  EXPECT_THROW(rate(1, 0), UserError);
}

TEST(JensenShannon, KnownValuesAndBases) {
  const std::vector<double> p = {1.0, 0.0};
  const std::vector<double> q = {0.0, 1.0};
  EXPECT_NEAR(js_divergence(p, q), std::log(2.0), 1e-12);  // disjoint supports: ln 2
  EXPECT_NEAR(js_divergence(p, q, LogBase::kTwo), 1.0, 1e-12);
  EXPECT_NEAR(js_divergence(p, p), 0.0, 1e-15);
  // Unnormalised inputs are normalised first; symmetric.
  const std::vector<double> a = {2.0, 6.0};  // (0.25, 0.75)
  const std::vector<double> b = {1.0, 1.0};  // (0.5, 0.5)
  // Hand value: M = (0.375, 0.625).
  const double expected = 0.5 * (0.25 * std::log(0.25 / 0.375) + 0.75 * std::log(0.75 / 0.625)) +
                          0.5 * (0.5 * std::log(0.5 / 0.375) + 0.5 * std::log(0.5 / 0.625));
  EXPECT_NEAR(js_divergence(a, b), expected, 1e-14);
  EXPECT_NEAR(js_divergence(b, a), expected, 1e-14);
  EXPECT_NEAR(expected, 0.033822, 1e-6);
  const std::vector<float> af = {2.f, 6.f};
  const std::vector<float> bf = {1.f, 1.f};
  EXPECT_NEAR(js_divergence(af, bf), expected, 1e-7);
}

TEST(JensenShannon, RejectsBadMaps) {
  const std::vector<double> p = {1.0, 2.0};
  const std::vector<double> q3 = {1.0, 2.0, 3.0};
  const std::vector<double> neg = {1.0, -2.0};
  const std::vector<double> zero = {0.0, 0.0};
  EXPECT_THROW(js_divergence(p, q3), UserError);
  EXPECT_THROW(js_divergence(p, neg), UserError);
  EXPECT_THROW(js_divergence(zero, p), UserError);
}

TEST(Median, OddEvenAndEmpty) {
  EXPECT_DOUBLE_EQ(median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_DOUBLE_EQ(median({4.0, 1.0, 3.0, 2.0}), 2.5);
  EXPECT_TRUE(std::isnan(median({})));
}

TEST(MannWhitney, MatchesScipyAsymptotic) {
  // scipy.stats.mannwhitneyu(a, b, method="asymptotic") (scipy 1.16): statistic, pvalue.
  const std::vector<double> a = {3.1, 1.2, 5.5, 2.2, 2.2, 7.0, 4.4}, b = {1.0, 2.2, 0.5, 0.7, 3.0};
  const MannWhitney r = mann_whitney(a, b);
  EXPECT_DOUBLE_EQ(r.u, 30.0);
  EXPECT_NEAR(r.auc, 30.0 / 35.0, 1e-15);
  EXPECT_NEAR(r.p_two_sided, 0.04969643417982582, 1e-12);
  const MannWhitney swapped = mann_whitney(b, a);
  EXPECT_DOUBLE_EQ(swapped.u, 5.0);
  EXPECT_NEAR(swapped.p_two_sided, r.p_two_sided, 1e-15);
  const std::vector<double> low = {1.0, 2.0, 3.0}, high = {4.0, 5.0, 6.0, 7.0};
  const MannWhitney s = mann_whitney(low, high);
  EXPECT_DOUBLE_EQ(s.auc, 0.0);
  EXPECT_NEAR(s.p_two_sided, 0.05182992721790968, 1e-12);
}

TEST(MannWhitney, AllTiedAndBadInput) {
  const std::vector<double> same = {2.0, 2.0, 2.0}, empty;
  const MannWhitney r = mann_whitney(same, same);
  EXPECT_DOUBLE_EQ(r.auc, 0.5);
  EXPECT_DOUBLE_EQ(r.p_two_sided, 1.0);
  EXPECT_THROW(mann_whitney(same, empty), UserError);
  const std::vector<double> bad = {1.0, std::nan("")};
  EXPECT_THROW(mann_whitney(bad, same), UserError);
}

}  // namespace
}  // namespace gp::stats
