#include "analysis/rollout_merge.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <tuple>

#include "analysis/report.h"
#include "analysis/rollouts.h"
#include "core/error.h"
#include "core/files.h"

namespace gp::analysis {
namespace fs = std::filesystem;

namespace {
// One CSV line. Appended piecewise: `"," + std::string` trips GCC 12's false -Wrestrict (bug 105329).
void append_line(std::string& text, const std::vector<std::string>& fields) {
  for (std::size_t k = 0; k < fields.size(); ++k) {
    if (k) text += ',';
    text += csv_field(fields[k]);
  }
  text += '\n';
}
}  // namespace

RolloutMergeSummary merge_rollout_csvs(const std::vector<fs::path>& in, const fs::path& out) {
  if (in.empty()) throw UserError("merge: no --in rollout files");
  if (fs::exists(out)) throw UserError(out.string() + ": already exists; not overwritten");
  struct Row {
    std::vector<std::string> fields;
    std::string where;  // FILE:LINE
  };
  std::vector<std::string> header;
  std::vector<Row> rows;
  std::size_t method = 0, task = 0, episode = 0, error = 0;
  for (const auto& path : in) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw UserError(path.string() + ": cannot read");
    std::stringstream buf;
    buf << f.rdbuf();
    CsvTable t = parse_csv_table(buf.str(), path.string());
    if (header.empty()) {
      header = t.header;
      auto col = [&](const char* name) { return csv_column(t, name, path.string()); };
      method = col("method");
      task = col("task");
      episode = col("episode");
      error = col("error");
    } else if (t.header != header) {
      throw UserError(path.string() + ": header differs from " + in.front().string() + "'s");
    }
    for (std::size_t i = 0; i < t.rows.size(); ++i)
      rows.push_back({std::move(t.rows[i]), path.string() + ":" + std::to_string(i + 2)});
  }
  using Id = std::tuple<std::string, std::string, std::string>;
  std::map<Id, std::size_t> good;  // identity -> row without error
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i].fields;
    if (!r[error].empty()) continue;
    const Id id{r[method], r[task], r[episode]};
    if (auto it = good.find(id); it != good.end())
      throw UserError(rows[i].where + ": method " + r[method] + ", task " + r[task] + ", episode " +
                      r[episode] + " was already run without error at " + rows[it->second].where);
    good[id] = i;
  }
  RolloutMergeSummary s;
  s.files = static_cast<std::int64_t>(in.size());
  std::string text;
  append_line(text, header);
  for (const auto& row : rows) {
    const auto& r = row.fields;
    if (!r[error].empty() && good.count({r[method], r[task], r[episode]})) {
      ++s.dropped_errors;
      continue;
    }
    append_line(text, r);
    ++s.rows;
  }
  if (out.has_parent_path()) fs::create_directories(out.parent_path());
  write_text_atomic(out, text);
  return s;
}

}  // namespace gp::analysis
