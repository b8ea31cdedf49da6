#include "analysis/cues.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <tuple>

#include "analysis/rollouts.h"
#include "core/error.h"
#include "core/files.h"
#include "core/stats.h"

namespace gp::analysis {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Point {
  double x = 0.0;
  double y = 0.0;
};

struct Request {
  std::optional<Point> cue;
  std::optional<Point> gaze;
};

struct Episode {
  bool success = false;
  bool errored = false;  // rollouts.csv's error set: the episode is left out, as stats does
  std::map<int, Request> steps;
};

using Key = std::tuple<std::string, std::string, std::string>;  // method, task, episode

void check(const CueOptions& o) {
  if (o.bin_steps <= 0)
    throw UserError("cue analysis: bin steps must be > 0, got " + std::to_string(o.bin_steps));
  if (o.max_lag < 0) throw UserError("cue analysis: max lag must be >= 0, got " + std::to_string(o.max_lag));
  if (o.head_width <= 0)
    throw UserError("cue analysis: head width must be > 0, got " + std::to_string(o.head_width));
  if (o.window_first < 0 || (o.window_end >= 0 && o.window_end <= o.window_first)) {
    throw UserError("cue analysis: window " + std::to_string(o.window_first) + ":" +
                    std::to_string(o.window_end) + " is empty or negative");
  }
}

CueRow summarize(const std::string& method, const std::string& task, const std::vector<const Episode*>& eps,
                 const CueOptions& o) {
  const double scale = 2160.0 / o.head_width;
  auto dist = [&](const Point& a, const Point& b) { return std::hypot(a.x - b.x, a.y - b.y) * scale; };
  auto in_window = [&](int step) {
    return step >= o.window_first && (o.window_end < 0 || step < o.window_end);
  };
  CueRow r;
  r.method = method;
  r.task = task;
  std::vector<double> all, ok, bad;
  std::map<int, std::vector<double>> bin_ok, bin_bad;
  std::vector<std::pair<double, bool>> window;  // episode error, success
  std::vector<std::vector<double>> lag_errors(2 * o.max_lag + 1);
  for (const Episode* e : eps) {
    ++r.episodes;
    r.successes += e->success;
    std::vector<double> in_win;
    for (const auto& [step, q] : e->steps) {
      ++r.requests;
      if (in_window(step) && q.cue) {
        for (int k = -o.max_lag; k <= o.max_lag; ++k) {
          const auto other = e->steps.find(step + k);
          if (other != e->steps.end() && other->second.gaze)
            lag_errors[k + o.max_lag].push_back(dist(*q.cue, *other->second.gaze));
        }
      }
      if (!q.cue || !q.gaze) continue;
      ++r.measured;
      const double d = dist(*q.cue, *q.gaze);
      all.push_back(d);
      (e->success ? ok : bad).push_back(d);
      (e->success ? bin_ok : bin_bad)[step / o.bin_steps].push_back(d);
      if (in_window(step)) in_win.push_back(d);
    }
    if (!in_win.empty()) window.emplace_back(stats::median(std::move(in_win)), e->success);
  }
  r.median_error = stats::median(all);
  r.median_error_success = stats::median(ok);
  r.median_error_failure = stats::median(bad);
  r.window_episodes = static_cast<std::int64_t>(window.size());
  std::vector<double> win_ok, win_bad;
  for (const auto& [err, s] : window) (s ? win_ok : win_bad).push_back(err);
  r.auc = kNaN;
  if (!win_ok.empty() && !win_bad.empty()) {
    const stats::MannWhitney mw = stats::mann_whitney(win_bad, win_ok);
    r.auc = mw.auc;
    r.p_mann_whitney = mw.p_two_sided;
  }
  if (window.size() >= 3) {
    std::sort(window.begin(), window.end());
    const std::size_t third = window.size() / 3;
    const std::size_t cuts[4] = {0, third, 2 * third, window.size()};
    for (int g = 0; g < 3; ++g) {
      CueTercile t;
      t.error_low = window[cuts[g]].first;
      t.error_high = window[cuts[g + 1] - 1].first;
      for (std::size_t i = cuts[g]; i < cuts[g + 1]; ++i) {
        ++t.episodes;
        t.successes += window[i].second;
      }
      r.terciles.push_back(t);
    }
  }
  r.error_best_lag = r.error_lag0 = kNaN;
  for (int k = -o.max_lag; k <= o.max_lag; ++k) {
    const double m = stats::median(lag_errors[k + o.max_lag]);
    if (k == 0) r.error_lag0 = m;
    if (std::isnan(m)) continue;
    // Ties go to the lag nearest 0, so a constant error reports no lag.
    if (std::isnan(r.error_best_lag) || m < r.error_best_lag ||
        (m == r.error_best_lag && std::abs(k) < std::abs(r.best_lag))) {
      r.error_best_lag = m;
      r.best_lag = k;
    }
  }
  std::set<int> bin_keys;
  for (const auto& [b, v] : bin_ok) bin_keys.insert(b);
  for (const auto& [b, v] : bin_bad) bin_keys.insert(b);
  for (const int b : bin_keys) {
    CueBin bin;
    bin.first_step = b * o.bin_steps;
    const auto a = bin_ok.find(b), z = bin_bad.find(b);
    bin.n_success = a == bin_ok.end() ? 0 : static_cast<std::int64_t>(a->second.size());
    bin.n_failure = z == bin_bad.end() ? 0 : static_cast<std::int64_t>(z->second.size());
    bin.median_success = a == bin_ok.end() ? kNaN : stats::median(a->second);
    bin.median_failure = z == bin_bad.end() ? kNaN : stats::median(z->second);
    r.bins.push_back(bin);
  }
  return r;
}

nlohmann::json number_or_null(double v) {
  return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v);
}

std::string window_text(const CueOptions& o) {
  return std::to_string(o.window_first) + ":" +
         (o.window_end < 0 ? std::string("end") : std::to_string(o.window_end));
}

}  // namespace

std::vector<CueRow> summarize_cues(const std::filesystem::path& cues_csv,
                                   const std::filesystem::path& rollouts_csv, const CueOptions& options) {
  check(options);
  const std::string rsrc = rollouts_csv.string(), csrc = cues_csv.string();
  const CsvTable rt = parse_csv_table(gp::read_text_file(rollouts_csv), rsrc);
  const std::size_t rm = csv_column(rt, "method", rsrc), rtk = csv_column(rt, "task", rsrc),
                    re = csv_column(rt, "episode", rsrc), rs = csv_column(rt, "success", rsrc);
  const auto error_col = std::find(rt.header.begin(), rt.header.end(), "error");
  std::map<Key, Episode> episodes;
  for (std::size_t i = 0; i < rt.rows.size(); ++i) {
    const auto& row = rt.rows[i];
    if (error_col != rt.header.end() && !row[error_col - rt.header.begin()].empty()) {
      episodes[{row[rm], row[rtk], row[re]}].errored = true;
      continue;
    }
    if (row[rs] != "0" && row[rs] != "1") {
      throw UserError(rsrc + ": row " + std::to_string(i + 1) + ": 'success' is '" + row[rs] +
                      "', not 0 or 1");
    }
    episodes[{row[rm], row[rtk], row[re]}].success = row[rs] == "1";
  }
  const CsvTable ct = parse_csv_table(gp::read_text_file(cues_csv), csrc);
  auto column = [&](const char* name) { return csv_column(ct, name, csrc); };
  const std::size_t cm = column("method"), ctk = column("task"), ce = column("episode"), cs = column("step"),
                    cx = column("cue_x"), cy = column("cue_y"), ox = column("operator_x"),
                    oy = column("operator_y"), ov = column("operator_valid");
  std::vector<std::string> methods;
  std::map<std::pair<std::string, std::string>, std::vector<const Episode*>> groups;
  for (std::size_t i = 0; i < ct.rows.size(); ++i) {
    const auto& row = ct.rows[i];
    const auto it = episodes.find({row[cm], row[ctk], row[ce]});
    if (it == episodes.end()) {
      throw UserError(csrc + ": row " + std::to_string(i + 1) + ": method " + row[cm] + ", task " + row[ctk] +
                      ", episode " + row[ce] + " has no row in " + rsrc);
    }
    const double step = csv_number(ct, i, cs, csrc);
    if (step < 0 || step != std::floor(step)) {
      throw UserError(csrc + ": row " + std::to_string(i + 1) + ": 'step' is '" + row[cs] +
                      "', not a non-negative integer");
    }
    if (it->second.errored) continue;
    Request q;
    if (!row[cx].empty() || !row[cy].empty())
      q.cue = Point{csv_number(ct, i, cx, csrc), csv_number(ct, i, cy, csrc)};
    if (row[ov] == "1") {
      q.gaze = Point{csv_number(ct, i, ox, csrc), csv_number(ct, i, oy, csrc)};
    } else if (row[ov] != "0") {
      throw UserError(csrc + ": row " + std::to_string(i + 1) + ": 'operator_valid' is '" + row[ov] +
                      "', not 0 or 1");
    }
    Episode& e = it->second;
    if (e.steps.empty()) {
      if (std::find(methods.begin(), methods.end(), row[cm]) == methods.end()) methods.push_back(row[cm]);
      groups[{row[cm], row[ctk]}].push_back(&e);
    }
    e.steps[static_cast<int>(step)] = q;
  }
  std::vector<CueRow> out;
  for (const auto& m : methods)
    for (const auto& [key, eps] : groups) {
      if (key.first != m) continue;
      CueRow r = summarize(key.first, key.second, eps, options);
      if (r.measured > 0) out.push_back(std::move(r));
    }
  return out;
}

std::string format_cues(const std::vector<CueRow>& rows, const CueOptions& options) {
  char buf[512];
  std::string s = "cue error, 2160-px units; window steps " + window_text(options) +
                  "; auc: P(a failure's window error > a success's)\n"
                  "method task episodes successes measured/requests median median_success median_failure "
                  "auc p best_lag error_best_lag error_lag0\n";
  for (const auto& r : rows) {
    std::snprintf(buf, sizeof buf, "%s %s %lld %lld %lld/%lld %.0f %.0f %.0f %.2f %.2g %+d %.0f %.0f\n",
                  r.method.c_str(), r.task.c_str(), static_cast<long long>(r.episodes),
                  static_cast<long long>(r.successes), static_cast<long long>(r.measured),
                  static_cast<long long>(r.requests), r.median_error, r.median_error_success,
                  r.median_error_failure, r.auc, r.p_mann_whitney, r.best_lag, r.error_best_lag,
                  r.error_lag0);
    s += buf;
  }
  for (const auto& r : rows) {
    s += "\n" + r.method + " " + r.task + ", episodes by window error:";
    for (const auto& t : r.terciles) {
      std::snprintf(buf, sizeof buf, " %.0f-%.0f px %lld/%lld succeed;", t.error_low, t.error_high,
                    static_cast<long long>(t.successes), static_cast<long long>(t.episodes));
      s += buf;
    }
    if (r.terciles.empty()) s += " fewer than 3 episodes";
    s += "\n  step: median error of successes (requests) | of failures (requests)\n";
    for (const auto& b : r.bins) {
      std::snprintf(buf, sizeof buf, "  %d: %.0f (%lld) | %.0f (%lld)\n", b.first_step, b.median_success,
                    static_cast<long long>(b.n_success), b.median_failure,
                    static_cast<long long>(b.n_failure));
      s += buf;
    }
  }
  return s;
}

nlohmann::json to_json(const std::vector<CueRow>& rows, const CueOptions& options) {
  auto a = nlohmann::json::array();
  for (const auto& r : rows) {
    auto terciles = nlohmann::json::array();
    for (const auto& t : r.terciles)
      terciles.push_back({{"error_low", t.error_low},
                          {"error_high", t.error_high},
                          {"episodes", t.episodes},
                          {"successes", t.successes}});
    auto bins = nlohmann::json::array();
    for (const auto& b : r.bins)
      bins.push_back({{"first_step", b.first_step},
                      {"median_success", number_or_null(b.median_success)},
                      {"n_success", b.n_success},
                      {"median_failure", number_or_null(b.median_failure)},
                      {"n_failure", b.n_failure}});
    a.push_back({{"method", r.method},
                 {"task", r.task},
                 {"episodes", r.episodes},
                 {"successes", r.successes},
                 {"requests", r.requests},
                 {"measured", r.measured},
                 {"median_error", number_or_null(r.median_error)},
                 {"median_error_success", number_or_null(r.median_error_success)},
                 {"median_error_failure", number_or_null(r.median_error_failure)},
                 {"window", window_text(options)},
                 {"window_episodes", r.window_episodes},
                 {"auc", number_or_null(r.auc)},
                 {"p_mann_whitney", r.p_mann_whitney},
                 {"terciles", terciles},
                 {"best_lag", r.best_lag},
                 {"error_best_lag", number_or_null(r.error_best_lag)},
                 {"error_lag0", number_or_null(r.error_lag0)},
                 {"bin_steps", options.bin_steps},
                 {"bins", bins}});
  }
  return a;
}

}  // namespace gp::analysis
