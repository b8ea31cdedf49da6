#include "analysis/rollouts.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "core/error.h"
#include "core/stats.h"

namespace gp::analysis {
namespace {

constexpr long long kMaxStage = 1000;

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

// Splits one CSV line: fields separated by commas, a field may be double-quoted (a comma inside
// it is data, "" is a quote). Unquoted fields are trimmed. Throws on an unterminated quote.
std::vector<std::string> split_fields(const std::string& line, const std::string& where) {
  std::vector<std::string> out;
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (true) {
    while (i < n && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::string field;
    if (i < n && line[i] == '"') {
      ++i;
      bool closed = false;
      while (i < n) {
        if (line[i] == '"') {
          if (i + 1 < n && line[i + 1] == '"') {
            field += '"';
            i += 2;
            continue;
          }
          ++i;
          closed = true;
          break;
        }
        field += line[i++];
      }
      if (!closed) throw UserError(where + ": unterminated quoted field");
      while (i < n && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
      if (i < n && line[i] != ',') throw UserError(where + ": text after a quoted field");
    } else {
      const std::size_t e = line.find(',', i);
      field = trim(line.substr(i, e == std::string::npos ? std::string::npos : e - i));
      i = e == std::string::npos ? n : e;
    }
    out.push_back(std::move(field));
    if (i >= n) break;
    ++i;  // the comma
    if (i == n) {
      out.emplace_back();
      break;
    }
  }
  return out;
}

void add_unique(std::vector<std::string>& list, const std::string& name) {
  if (std::find(list.begin(), list.end(), name) == list.end()) list.push_back(name);
}

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

std::string pad(const std::string& s, std::size_t width) {
  return s.size() >= width ? s : s + std::string(width - s.size(), ' ');
}

std::string format_p(double p) {
  if (p < 1e-3) return fmt("%.1e", p);
  return fmt("%.3f", p);
}

}  // namespace

std::vector<Rollout> parse_rollouts_csv(const std::string& text, const std::string& source) {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  std::vector<std::string> header;
  int col_method = -1, col_task = -1, col_success = -1, col_stage = -1, col_error = -1;
  std::vector<Rollout> out;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::string where = source + ":" + std::to_string(line_no);
    const auto fields = split_fields(t, where);
    if (header.empty()) {
      header = fields;
      for (int i = 0; i < static_cast<int>(fields.size()); ++i) {
        const std::string& name = fields[i];
        int ignored = -1;
        const bool informational = std::find(kInformationalColumns.begin(), kInformationalColumns.end(),
                                             name) != kInformationalColumns.end();
        int* slot = name == "method"    ? &col_method
                    : name == "task"    ? &col_task
                    : name == "success" ? &col_success
                    : name == "stage"   ? &col_stage
                    : name == "error"   ? &col_error
                    : informational     ? &ignored
                                        : nullptr;
        if (slot == nullptr) {
          throw UserError(where + ": unknown column '" + name +
                          "' in header (expected method,task,success[,stage][,error] and any of "
                          "episode,seed,instruction,progress,steps,seconds)");
        }
        if (*slot >= 0) throw UserError(where + ": column '" + name + "' appears twice in the header");
        *slot = i;
      }
      for (const auto& [col, name] :
           {std::pair{col_method, "method"}, {col_task, "task"}, {col_success, "success"}}) {
        if (col < 0) throw UserError(where + ": header lacks column '" + std::string(name) + "'");
      }
      continue;
    }
    if (fields.size() != header.size()) {
      throw UserError(where + ": expected " + std::to_string(header.size()) + " columns, got " +
                      std::to_string(fields.size()));
    }
    if (col_error >= 0 && !fields[col_error].empty()) continue;  // an error is not a failure: not counted
    Rollout r;
    r.method = fields[col_method];
    r.task = fields[col_task];
    if (r.method.empty())
      throw UserError(where + ": column 'method' (column " + std::to_string(col_method + 1) + ") is empty");
    if (r.task.empty())
      throw UserError(where + ": column 'task' (column " + std::to_string(col_task + 1) + ") is empty");
    if (r.task == kPooledTask)
      throw UserError(where + ": column 'task': the name 'pooled' is reserved for the pooled row");
    const std::string& s = fields[col_success];
    if (s != "0" && s != "1") {
      throw UserError(where + ": column 'success' (column " + std::to_string(col_success + 1) +
                      ") must be 0 or 1, got '" + s + "'");
    }
    r.success = s == "1";
    if (col_stage >= 0 && !fields[col_stage].empty()) {
      const std::string& st = fields[col_stage];
      std::size_t used = 0;
      long long v = -1;
      try {
        v = std::stoll(st, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      // The stage curve has one point per stage, so an absurd stage would allocate without
      // bound (found by fuzz_rollouts); tasks have a handful of stages.
      if (used != st.size() || v < 0 || v > kMaxStage) {
        throw UserError(where + ": column 'stage' (column " + std::to_string(col_stage + 1) +
                        ") must be an integer in [0, " + std::to_string(kMaxStage) + "], got '" + st + "'");
      }
      r.stage = v;
    }
    out.push_back(std::move(r));
  }
  if (header.empty()) throw UserError(source + ": empty file (no header line)");
  if (out.empty())
    throw UserError(source + ": no rollouts after the header (rows with an error do not count)");
  return out;
}

CsvTable parse_csv_table(const std::string& text, const std::string& source) {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  CsvTable t;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string l = trim(line);
    if (l.empty() || l[0] == '#') continue;
    const std::string where = source + ":" + std::to_string(line_no);
    auto fields = split_fields(l, where);
    if (t.header.empty()) {
      t.header = std::move(fields);
      continue;
    }
    if (fields.size() != t.header.size())
      throw UserError(where + ": expected " + std::to_string(t.header.size()) + " columns, got " +
                      std::to_string(fields.size()));
    t.rows.push_back(std::move(fields));
  }
  return t;
}

std::size_t csv_column(const CsvTable& t, const std::string& name, const std::string& source) {
  const auto it = std::find(t.header.begin(), t.header.end(), name);
  if (it == t.header.end()) throw UserError(source + ": no column '" + name + "'");
  return static_cast<std::size_t>(it - t.header.begin());
}

double csv_number(const CsvTable& t, std::size_t row, std::size_t col, const std::string& source) {
  const std::string& v = t.rows[row][col];
  try {
    std::size_t used = 0;
    const double x = std::stod(v, &used);
    if (used == v.size() && std::isfinite(x)) return x;
  } catch (const std::exception&) {
  }
  throw UserError(source + ": row " + std::to_string(row + 1) + ": '" + t.header[col] + "' is '" + v +
                  "', not a number");
}

std::string csv_field(const std::string& value) {
  const bool quote =
      value.find_first_of(",\"\n") != std::string::npos ||
      (!value.empty() && (value.front() == ' ' || value.back() == ' ' || value.front() == '#'));
  if (!quote) return value;
  std::string out = "\"";
  for (char c : value) {
    if (c == '\n') throw UserError("csv field: a newline cannot be written ('" + value + "')");
    out += c;
    if (c == '"') out += '"';
  }
  return out + "\"";
}

std::vector<Rollout> read_rollouts_csv(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UserError(path.string() + ": cannot open rollout CSV");
  std::ostringstream buf;
  buf << in.rdbuf();
  return parse_rollouts_csv(buf.str(), path.string());
}

RolloutTables summarize_rollouts(const std::vector<Rollout>& rollouts,
                                 const std::optional<std::string>& baseline) {
  RolloutTables t;
  std::map<std::pair<std::string, std::string>, stats::Counts> counts;
  std::map<std::pair<std::string, std::string>, std::vector<std::int64_t>> stages;
  bool have_stage = false;
  for (const Rollout& r : rollouts) {
    add_unique(t.methods, r.method);
    add_unique(t.tasks, r.task);
    auto& c = counts[{r.method, r.task}];
    c.n += 1;
    c.successes += r.success ? 1 : 0;
    if (r.stage) {
      have_stage = true;
      stages[{r.method, r.task}].push_back(*r.stage);
    }
  }
  auto make_row = [](const std::string& m, const std::string& task, stats::Counts c) {
    const auto ci = stats::wilson_interval(c.successes, c.n);
    return RateRow{
        m, task, c.n, c.successes, 100.0 * stats::rate(c.successes, c.n), 100.0 * ci.low, 100.0 * ci.high};
  };
  for (const std::string& m : t.methods) {
    std::vector<stats::Counts> parts;
    for (const std::string& task : t.tasks) {
      auto it = counts.find({m, task});
      if (it == counts.end()) continue;
      t.rates.push_back(make_row(m, task, it->second));
      parts.push_back(it->second);
    }
    if (parts.size() > 1) t.rates.push_back(make_row(m, kPooledTask, stats::pooled(parts)));
  }
  if (baseline) {
    if (std::find(t.methods.begin(), t.methods.end(), *baseline) == t.methods.end()) {
      std::string known;
      for (const auto& m : t.methods) known += (known.empty() ? "" : ", ") + m;
      throw UserError("--baseline '" + *baseline + "' is not a method in the rollouts (methods: " + known +
                      ")");
    }
    auto compare = [&](const std::string& m, const std::string& task, stats::Counts a, stats::Counts b) {
      const double ra = stats::rate(a.successes, a.n), rb = stats::rate(b.successes, b.n);
      return Comparison{m,
                        *baseline,
                        task,
                        100.0 * (ra - rb),
                        stats::fisher_exact_two_sided(a.successes, a.n, b.successes, b.n),
                        100.0 * stats::headroom_gain(ra, rb)};
    };
    for (const std::string& m : t.methods) {
      if (m == *baseline) continue;
      std::vector<stats::Counts> mine, theirs;
      for (const std::string& task : t.tasks) {
        auto a = counts.find({m, task});
        auto b = counts.find({*baseline, task});
        if (a == counts.end() || b == counts.end()) continue;
        t.comparisons.push_back(compare(m, task, a->second, b->second));
        mine.push_back(a->second);
        theirs.push_back(b->second);
      }
      if (mine.size() > 1)
        t.comparisons.push_back(compare(m, kPooledTask, stats::pooled(mine), stats::pooled(theirs)));
    }
  }
  if (have_stage) {
    for (const std::string& m : t.methods) {
      for (const std::string& task : t.tasks) {
        auto it = stages.find({m, task});
        if (it == stages.end()) continue;
        const auto& v = it->second;
        StageCurve c{m, task, static_cast<std::int64_t>(v.size()), 0.0, {}};
        const std::int64_t k_max = *std::max_element(v.begin(), v.end());
        double sum = 0.0;
        for (auto s : v) sum += static_cast<double>(s);
        c.mean_stage = sum / static_cast<double>(v.size());
        for (std::int64_t k = 1; k <= k_max; ++k) {
          const auto reached = std::count_if(v.begin(), v.end(), [k](std::int64_t s) { return s >= k; });
          c.reached_pct.push_back(100.0 * static_cast<double>(reached) / static_cast<double>(v.size()));
        }
        t.stages.push_back(std::move(c));
      }
    }
  }
  return t;
}

nlohmann::json to_json(const RolloutTables& t) {
  nlohmann::json j;
  j["rates"] = nlohmann::json::array();
  for (const auto& r : t.rates) {
    j["rates"].push_back({{"method", r.method},
                          {"task", r.task},
                          {"n", r.n},
                          {"successes", r.successes},
                          {"rate", r.rate},
                          {"wilson_low", r.wilson_low},
                          {"wilson_high", r.wilson_high}});
  }
  j["comparisons"] = nlohmann::json::array();
  for (const auto& c : t.comparisons) {
    nlohmann::json row = {{"method", c.method},
                          {"baseline", c.baseline},
                          {"task", c.task},
                          {"delta_pts", c.delta_pts},
                          {"p_fisher", c.p_fisher}};
    row["headroom_gain"] =
        std::isnan(c.headroom_gain) ? nlohmann::json(nullptr) : nlohmann::json(c.headroom_gain);
    j["comparisons"].push_back(row);
  }
  if (!t.stages.empty()) {
    j["stages"] = nlohmann::json::array();
    for (const auto& s : t.stages) {
      j["stages"].push_back({{"method", s.method},
                             {"task", s.task},
                             {"n", s.n},
                             {"mean_stage", s.mean_stage},
                             {"reached_pct", s.reached_pct}});
    }
  }
  return j;
}

std::string format_tables(const RolloutTables& t) {
  std::ostringstream out;
  std::map<std::pair<std::string, std::string>, const RateRow*> cell;
  for (const auto& r : t.rates) cell[{r.method, r.task}] = &r;
  std::vector<std::string> rows = t.tasks;
  rows.push_back(kPooledTask);
  std::size_t task_w = 6;
  for (const auto& task : rows) task_w = std::max(task_w, task.size() + 2);
  constexpr std::size_t kCellW = 24;
  out << "Success rate, % [Wilson 95% CI] (n)\n" << pad("task", task_w);
  for (const auto& m : t.methods) out << pad(m, kCellW);
  out << "\n";
  for (const auto& task : rows) {
    bool any = false;
    for (const auto& m : t.methods) any = any || cell.count({m, task});
    if (!any) continue;
    out << pad(task, task_w);
    for (const auto& m : t.methods) {
      auto it = cell.find({m, task});
      if (it == cell.end()) {
        out << pad("-", kCellW);
        continue;
      }
      const RateRow& r = *it->second;
      out << pad(fmt("%.1f", r.rate) + " [" + fmt("%.1f", r.wilson_low) + "," + fmt("%.1f", r.wilson_high) +
                     "] (" + std::to_string(r.n) + ")",
                 kCellW);
    }
    out << "\n";
  }
  if (!t.comparisons.empty()) {
    out << "\nChange over baseline '" << t.comparisons.front().baseline
        << "' (points; two-sided Fisher exact p; headroom-normalised gain)\n";
    std::size_t method_w = 8;
    for (const auto& c : t.comparisons) method_w = std::max(method_w, c.method.size() + 2);
    out << pad("method", method_w) << pad("task", task_w) << pad("delta", 9) << pad("p", 10) << "gain\n";
    for (const auto& c : t.comparisons) {
      out << pad(c.method, method_w) << pad(c.task, task_w) << pad(fmt("%+.1f", c.delta_pts), 9)
          << pad(format_p(c.p_fisher) + (c.p_fisher < 0.05 ? " *" : ""), 10)
          << (std::isnan(c.headroom_gain) ? std::string("-") : fmt("%.0f%%", c.headroom_gain)) << "\n";
    }
    out << "(* p < 0.05)\n";
  }
  if (!t.stages.empty()) {
    out << "\nStage-wise success: % of rollouts reaching at least stage k\n";
    for (const auto& s : t.stages) {
      out << pad(s.method, 16) << pad(s.task, task_w) << "mean " << fmt("%.2f", s.mean_stage) << "  ";
      for (std::size_t k = 0; k < s.reached_pct.size(); ++k)
        out << (k ? " " : "") << fmt("%.0f", s.reached_pct[k]);
      out << "\n";
    }
  }
  return out.str();
}

}  // namespace gp::analysis
