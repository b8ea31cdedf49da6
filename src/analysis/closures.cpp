#include "analysis/closures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "analysis/rollouts.h"
#include "core/error.h"
#include "core/files.h"
#include "core/stats.h"

namespace gp::analysis {
std::vector<ClosureRow> summarize_closures(const std::filesystem::path& csv) {
  const CsvTable t = parse_csv_table(gp::read_text_file(csv), csv.string());
  auto column = [&](const char* name) { return csv_column(t, name, csv.string()); };
  const std::size_t cm = column("method"), ct = column("task"), ce = column("episode"),
                    ctook = column("took"), cn = column("nearest"), cx = column("dxy_m"), cz = column("dz_m");
  struct Acc {
    ClosureRow row;
    std::set<std::string> episodes;
    std::vector<double> xy, z;
  };
  std::vector<std::string> methods;
  std::map<std::pair<std::string, std::string>, Acc> acc;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const auto& r = t.rows[i];
    if (std::find(methods.begin(), methods.end(), r[cm]) == methods.end()) methods.push_back(r[cm]);
    Acc& a = acc[{r[cm], r[ct]}];
    a.row.method = r[cm];
    a.row.task = r[ct];
    a.episodes.insert(r[ce]);
    ++a.row.closures;
    if (!r[ctook].empty()) {
      ++a.row.took;
      continue;
    }
    if (r[cn].empty()) continue;
    const double xy = 100.0 * csv_number(t, i, cx, csv.string()),
                 z = 100.0 * csv_number(t, i, cz, csv.string());
    ++a.row.misses;
    a.xy.push_back(xy);
    a.z.push_back(z);
    a.row.near_misses += xy <= 5.0 && std::abs(z) <= 8.0;
    a.row.far_misses += xy > 10.0;
  }
  std::vector<ClosureRow> out;
  for (const auto& m : methods)
    for (auto& [key, a] : acc) {
      if (key.first != m) continue;
      a.row.episodes = static_cast<std::int64_t>(a.episodes.size());
      a.row.median_miss_xy_cm = a.xy.empty() ? 0.0 : stats::median(a.xy);
      a.row.median_miss_z_cm = a.z.empty() ? 0.0 : stats::median(a.z);
      out.push_back(a.row);
    }
  return out;
}

std::string format_closures(const std::vector<ClosureRow>& rows) {
  std::string s =
      "method task closures took% misses median_miss_xy_cm median_miss_z_cm near_miss% far_miss%\n";
  char buf[256];
  for (const auto& r : rows) {
    const auto pct = [](std::int64_t k, std::int64_t n) { return n > 0 ? 100.0 * k / n : 0.0; };
    std::snprintf(buf, sizeof buf, "%s %s %lld %.0f %lld %.1f %.1f %.0f %.0f\n", r.method.c_str(),
                  r.task.c_str(), static_cast<long long>(r.closures), pct(r.took, r.closures),
                  static_cast<long long>(r.misses), r.median_miss_xy_cm, r.median_miss_z_cm,
                  pct(r.near_misses, r.misses), pct(r.far_misses, r.misses));
    s += buf;
  }
  return s;
}

nlohmann::json to_json(const std::vector<ClosureRow>& rows) {
  auto a = nlohmann::json::array();
  for (const auto& r : rows)
    a.push_back({{"method", r.method},
                 {"task", r.task},
                 {"episodes_with_closures", r.episodes},
                 {"closures", r.closures},
                 {"took", r.took},
                 {"misses", r.misses},
                 {"median_miss_xy_cm", r.median_miss_xy_cm},
                 {"median_miss_z_cm", r.median_miss_z_cm},
                 {"near_misses", r.near_misses},
                 {"far_misses", r.far_misses}});
  return a;
}

}  // namespace gp::analysis
