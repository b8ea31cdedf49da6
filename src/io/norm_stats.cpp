#include "io/norm_stats.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "io/lerobot.h"

namespace gp::io {

namespace {

std::vector<double> linspace(double a, double b, int bins) {
  std::vector<double> e(static_cast<std::size_t>(bins) + 1);
  const double step = (b - a) / bins;
  for (int i = 0; i <= bins; ++i) e[i] = a + step * i;
  e[bins] = b;
  return e;
}

// Bin of x among uniform edges as numpy.histogram assigns it ([e_i, e_i+1), the last bin
// closed); -1 outside [e_0, e_n].
int bin_of(double x, const std::vector<double>& e) {
  const int n = static_cast<int>(e.size()) - 1;
  if (!(x >= e.front() && x <= e.back())) return -1;
  if (x == e.back()) return n - 1;
  int i = static_cast<int>(std::floor((x - e.front()) * (n / (e.back() - e.front()))));
  i = std::clamp(i, 0, n - 1);
  if (x < e[i])
    --i;
  else if (i != n - 1 && x >= e[i + 1])
    ++i;
  return std::clamp(i, 0, n - 1);
}

double unnormalize(double x, double lo, double hi) { return x * (hi - lo) + lo; }
double normalize(double x, double lo, double hi) { return (x - lo) / (hi - lo); }

// openpi aloha_policy: gripper position (Aloha's linear space) to pi0's angular space.
double gripper_to_angular(double v) {
  v = unnormalize(v, 0.01844, 0.05800);
  const double arm = 0.036, horn = 0.022;
  double s = (horn * horn + v * v - arm * arm) / (2 * horn * v);
  v = std::asin(std::clamp(s, -1.0, 1.0));
  return normalize(v, 0.4, 1.5);
}
double gripper_from_angular_inv(double v) {
  v = unnormalize(v, -0.6213, 1.4910);
  return normalize(v, 0.4, 1.5);
}
const int kFlip[14] = {1, -1, -1, 1, 1, 1, 1, 1, -1, -1, 1, 1, 1, 1};

nlohmann::ordered_json json_vector(const std::vector<double>& v) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (double x : v) a.push_back(x);
  return a;
}

}  // namespace

void RunningStats::update(const double* rows, std::int64_t n, std::int64_t dim) {
  if (n <= 0) return;
  if (count_ == 0) {
    dim_ = dim;
    mean_.assign(dim, 0.0);
    mean_sq_.assign(dim, 0.0);
    min_.assign(dim, 0.0);
    max_.assign(dim, 0.0);
    for (std::int64_t k = 0; k < dim; ++k) {
      double lo = rows[k], hi = rows[k];
      for (std::int64_t r = 1; r < n; ++r) {
        lo = std::min(lo, rows[r * dim + k]);
        hi = std::max(hi, rows[r * dim + k]);
      }
      min_[k] = lo;
      max_[k] = hi;
    }
    hist_.assign(dim, std::vector<double>(kBins, 0.0));
    edges_.clear();
    for (std::int64_t k = 0; k < dim; ++k)
      edges_.push_back(linspace(min_[k] - 1e-10, max_[k] + 1e-10, kBins));
  } else {
    if (dim != dim_) {
      throw UserError("norm stats: rows of " + std::to_string(dim) + " values after rows of " +
                      std::to_string(dim_));
    }
    bool changed = false;
    for (std::int64_t k = 0; k < dim; ++k) {
      for (std::int64_t r = 0; r < n; ++r) {
        const double x = rows[r * dim + k];
        if (x > max_[k]) {
          max_[k] = x;
          changed = true;
        }
        if (x < min_[k]) {
          min_[k] = x;
          changed = true;
        }
      }
    }
    if (changed) rebin();
  }
  count_ += n;
  for (std::int64_t k = 0; k < dim; ++k) {
    double s = 0, s2 = 0;
    for (std::int64_t r = 0; r < n; ++r) {
      const double x = rows[r * dim + k];
      s += x;
      s2 += x * x;
    }
    const double w = static_cast<double>(n) / static_cast<double>(count_);
    mean_[k] += (s / n - mean_[k]) * w;
    mean_sq_[k] += (s2 / n - mean_sq_[k]) * w;
  }
  add_to_histograms(rows, n);
}

void RunningStats::rebin() {
  for (std::int64_t k = 0; k < dim_; ++k) {
    std::vector<double> edges = linspace(min_[k] - 1e-10, max_[k] + 1e-10, kBins);
    std::vector<double> h(kBins, 0.0);
    for (int b = 0; b < kBins; ++b) {
      if (hist_[k][b] == 0.0) continue;
      const int nb = bin_of(edges_[k][b], edges);  // the old bin's left edge
      if (nb >= 0) h[nb] += hist_[k][b];
    }
    hist_[k] = std::move(h);
    edges_[k] = std::move(edges);
  }
}

void RunningStats::add_to_histograms(const double* rows, std::int64_t n) {
  for (std::int64_t k = 0; k < dim_; ++k) {
    for (std::int64_t r = 0; r < n; ++r) {
      const int b = bin_of(rows[r * dim_ + k], edges_[k]);
      if (b >= 0) hist_[k][b] += 1.0;
    }
  }
}

nlohmann::ordered_json RunningStats::statistics() const {
  if (count_ < 2) throw UserError("norm stats: cannot compute statistics for fewer than 2 vectors");
  std::vector<double> sd(dim_), q01(dim_), q99(dim_);
  for (std::int64_t k = 0; k < dim_; ++k) {
    sd[k] = std::sqrt(std::max(0.0, mean_sq_[k] - mean_[k] * mean_[k]));
    for (auto [q, out] : {std::pair<double, std::vector<double>*>{0.01, &q01}, {0.99, &q99}}) {
      const double target = q * static_cast<double>(count_);
      double acc = 0;
      int idx = 0;
      for (; idx < kBins; ++idx) {
        acc += hist_[k][idx];
        if (acc >= target) break;
      }
      (*out)[k] = edges_[k][std::min(idx, kBins)];
    }
  }
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  j["mean"] = json_vector(mean_);
  j["std"] = json_vector(sd);
  j["q01"] = json_vector(q01);
  j["q99"] = json_vector(q99);
  return j;
}

std::vector<bool> parse_bool_mask(const std::string& spec) {
  std::vector<bool> mask;
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) {
    int n = 0;
    try {
      std::size_t used = 0;
      n = std::stoi(item, &used);
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw UserError("--delta-actions: expected comma-separated non-zero integers (e.g. 6,-1,6,-1), got '" +
                      spec + "'");
    }
    if (n == 0) throw UserError("--delta-actions: 0 in '" + spec + "'");
    mask.insert(mask.end(), static_cast<std::size_t>(std::abs(n)), n > 0);
  }
  if (mask.empty()) throw UserError("--delta-actions: empty mask");
  return mask;
}

nlohmann::ordered_json compute_norm_stats(const NormStatsOptions& o) {
  if (o.action_horizon < 1)
    throw UserError("--action-horizon must be >= 1, got " + std::to_string(o.action_horizon));
  const LeRobotDataset ds = LeRobotDataset::open(o.dataset);
  const std::string where = o.dataset.string();
  for (const auto* key : {&o.state_key, &o.action_key}) {
    if (!ds.has_feature(*key))
      throw UserError(where + ": no feature '" + *key + "' (--state-key / --action-key)");
  }
  RunningStats state_stats, action_stats;
  for (std::int64_t i = 0; i < ds.num_episodes(); ++i) {
    const std::int64_t ep = ds.episode_index_at(i);
    const Column state = ds.read_column(ep, o.state_key);
    const Column action = ds.read_column(ep, o.action_key);
    const std::int64_t T = ds.episode(ep).length;
    const std::int64_t sd = state.dim, ad = action.dim;
    if (o.aloha_adapt_to_pi && (sd != 14 || ad != 14)) {
      throw UserError(where + ": --aloha-adapt-to-pi needs 14-D state and actions, got " +
                      std::to_string(sd) + " and " + std::to_string(ad));
    }
    if (!o.delta_mask.empty() && (static_cast<std::int64_t>(o.delta_mask.size()) > sd ||
                                  static_cast<std::int64_t>(o.delta_mask.size()) > ad)) {
      throw UserError("--delta-actions: mask of " + std::to_string(o.delta_mask.size()) +
                      " dims is longer than state (" + std::to_string(sd) + ") or actions (" +
                      std::to_string(ad) + ")");
    }
    std::vector<double> s(sd), chunk(static_cast<std::size_t>(o.action_horizon * ad));
    for (std::int64_t t = 0; t < T; ++t) {
      for (std::int64_t k = 0; k < sd; ++k) s[k] = state.at(t, k);
      for (int h = 0; h < o.action_horizon; ++h) {
        const std::int64_t src = std::min<std::int64_t>(t + h, T - 1);
        for (std::int64_t k = 0; k < ad; ++k) chunk[h * ad + k] = action.at(src, k);
      }
      if (o.aloha_adapt_to_pi) {
        for (int k = 0; k < 14; ++k) s[k] *= kFlip[k];
        s[6] = gripper_to_angular(s[6]);
        s[13] = gripper_to_angular(s[13]);
        for (int h = 0; h < o.action_horizon; ++h) {
          double* a = &chunk[h * ad];
          for (int k = 0; k < 14; ++k) a[k] *= kFlip[k];
          a[6] = gripper_from_angular_inv(a[6]);
          a[13] = gripper_from_angular_inv(a[13]);
        }
      }
      if (!o.delta_mask.empty()) {
        for (int h = 0; h < o.action_horizon; ++h) {
          for (std::size_t k = 0; k < o.delta_mask.size(); ++k) {
            if (o.delta_mask[k]) chunk[h * ad + k] -= s[k];
          }
        }
      }
      state_stats.update(s.data(), 1, sd);
      action_stats.update(chunk.data(), o.action_horizon, ad);
    }
  }
  nlohmann::ordered_json stats = nlohmann::ordered_json::object();
  stats["state"] = state_stats.statistics();
  stats["actions"] = action_stats.statistics();
  nlohmann::ordered_json doc = nlohmann::ordered_json::object();
  doc["norm_stats"] = stats;
  return doc;
}

}  // namespace gp::io
