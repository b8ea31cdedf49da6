#include "core/stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"

namespace gp::stats {
namespace {

void check_counts(std::int64_t successes, std::int64_t n, const char* what) {
  if (n < 0 || successes < 0 || successes > n) {
    throw UserError(std::string(what) + ": need 0 <= successes <= n, got successes=" +
                    std::to_string(successes) + " n=" + std::to_string(n));
  }
}

// log of the hypergeometric probability of x successes in group 1, margins fixed.
double log_hypergeometric(std::int64_t x, std::int64_t n1, std::int64_t n2, std::int64_t total_successes) {
  auto log_choose = [](std::int64_t n, std::int64_t k) {
    return std::lgamma(static_cast<double>(n + 1)) - std::lgamma(static_cast<double>(k + 1)) -
           std::lgamma(static_cast<double>(n - k + 1));
  };
  return log_choose(n1, x) + log_choose(n2, total_successes - x) - log_choose(n1 + n2, total_successes);
}

template <typename T>
double js_divergence_impl(std::span<const T> p, std::span<const T> q, LogBase base) {
  if (p.size() != q.size()) {
    throw UserError("js_divergence: maps differ in size (" + std::to_string(p.size()) + " vs " +
                    std::to_string(q.size()) + " values)");
  }
  if (p.empty()) throw UserError("js_divergence: empty maps");
  auto total = [](std::span<const T> v, const char* name) {
    double sum = 0.0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      const double x = static_cast<double>(v[i]);
      if (!(x >= 0.0) || !std::isfinite(x)) {
        throw UserError(std::string("js_divergence: map ") + name + " has a negative or non-finite value " +
                        std::to_string(x) + " at index " + std::to_string(i));
      }
      sum += x;
    }
    if (!(sum > 0.0)) throw UserError(std::string("js_divergence: map ") + name + " sums to 0");
    return sum;
  };
  const double sp = total(p, "P");
  const double sq = total(q, "Q");
  double kl_pm = 0.0;
  double kl_qm = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double a = static_cast<double>(p[i]) / sp;
    const double b = static_cast<double>(q[i]) / sq;
    const double m = 0.5 * (a + b);
    if (a > 0.0) kl_pm += a * std::log(a / m);
    if (b > 0.0) kl_qm += b * std::log(b / m);
  }
  double jsd = 0.5 * (kl_pm + kl_qm);
  if (base == LogBase::kTwo) jsd /= std::log(2.0);
  return std::max(0.0, jsd);
}

}  // namespace

double rate(std::int64_t successes, std::int64_t n) {
  check_counts(successes, n, "rate");
  if (n == 0) throw UserError("rate: no trials (n = 0)");
  return static_cast<double>(successes) / static_cast<double>(n);
}

Interval wilson_interval(std::int64_t successes, std::int64_t n, double z) {
  check_counts(successes, n, "wilson_interval");
  if (n == 0) throw UserError("wilson_interval: no trials (n = 0)");
  const double nn = static_cast<double>(n);
  const double p = static_cast<double>(successes) / nn;
  const double z2 = z * z;
  const double denom = 1.0 + z2 / nn;
  const double centre = (p + z2 / (2.0 * nn)) / denom;
  const double half = z * std::sqrt(p * (1.0 - p) / nn + z2 / (4.0 * nn * nn)) / denom;
  // At 0 and n the bounds are exactly 0 and 1; say so rather than trust the rounding.
  const double low = successes == 0 ? 0.0 : std::max(0.0, centre - half);
  const double high = successes == n ? 1.0 : std::min(1.0, centre + half);
  return {low, high};
}

double fisher_exact_two_sided(std::int64_t s1, std::int64_t n1, std::int64_t s2, std::int64_t n2) {
  check_counts(s1, n1, "fisher_exact_two_sided (group 1)");
  check_counts(s2, n2, "fisher_exact_two_sided (group 2)");
  const std::int64_t k = s1 + s2;  // total successes
  const std::int64_t lo = std::max<std::int64_t>(0, k - n2);
  const std::int64_t hi = std::min(k, n1);
  if (lo == hi) return 1.0;
  const double log_obs = log_hypergeometric(s1, n1, n2, k);
  constexpr double kRelTol = 1.0 + 1e-7;
  double p = 0.0;
  for (std::int64_t x = lo; x <= hi; ++x) {
    // Probabilities relative to the observed table's, so the tolerance is relative.
    const double ratio = std::exp(log_hypergeometric(x, n1, n2, k) - log_obs);
    if (ratio <= kRelTol) p += ratio;
  }
  return std::min(1.0, p * std::exp(log_obs));
}

double headroom_gain(double rate_method, double rate_baseline) {
  if (rate_baseline >= 1.0) return std::numeric_limits<double>::quiet_NaN();
  return (rate_method - rate_baseline) / (1.0 - rate_baseline);
}

Counts pooled(std::span<const Counts> parts) {
  Counts out;
  for (const Counts& c : parts) {
    check_counts(c.successes, c.n, "pooled");
    out.successes += c.successes;
    out.n += c.n;
  }
  return out;
}

double median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

MannWhitney mann_whitney(std::span<const double> a, std::span<const double> b) {
  if (a.empty() || b.empty()) {
    throw UserError("mann_whitney: empty sample (" + std::to_string(a.size()) + " and " +
                    std::to_string(b.size()) + " values)");
  }
  struct Value {
    double x;
    bool in_a;
  };
  std::vector<Value> all;
  all.reserve(a.size() + b.size());
  for (const double x : a) all.push_back({x, true});
  for (const double x : b) all.push_back({x, false});
  for (const Value& v : all)
    if (!std::isfinite(v.x)) throw UserError("mann_whitney: non-finite value " + std::to_string(v.x));
  std::sort(all.begin(), all.end(), [](const Value& l, const Value& r) { return l.x < r.x; });
  const double n1 = static_cast<double>(a.size()), n2 = static_cast<double>(b.size()), n = n1 + n2;
  double rank_sum_a = 0.0, tie_term = 0.0;
  for (std::size_t i = 0; i < all.size();) {
    std::size_t j = i;
    while (j < all.size() && all[j].x == all[i].x) ++j;
    const double mid_rank = 0.5 * static_cast<double>(i + 1 + j);
    for (std::size_t k = i; k < j; ++k)
      if (all[k].in_a) rank_sum_a += mid_rank;
    const double t = static_cast<double>(j - i);
    tie_term += t * t * t - t;
    i = j;
  }
  MannWhitney r;
  r.u = rank_sum_a - n1 * (n1 + 1.0) / 2.0;
  r.auc = r.u / (n1 * n2);
  const double variance = n1 * n2 / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0)));
  if (!(variance > 0.0)) return r;
  const double z = (std::max(r.u, n1 * n2 - r.u) - n1 * n2 / 2.0 - 0.5) / std::sqrt(variance);
  r.p_two_sided = std::min(1.0, std::erfc(z / std::sqrt(2.0)));
  return r;
}

double js_divergence(std::span<const double> p, std::span<const double> q, LogBase base) {
  return js_divergence_impl(p, q, base);
}

double js_divergence(std::span<const float> p, std::span<const float> q, LogBase base) {
  return js_divergence_impl(p, q, base);
}

}  // namespace gp::stats
