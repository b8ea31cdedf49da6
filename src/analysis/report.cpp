#include "analysis/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "analysis/svg.h"
#include "core/error.h"

namespace gp::analysis {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using svg::escape;

std::optional<std::string> read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream b;
  b << in.rdbuf();
  return b.str();
}

json parse_json(const std::string& text, const fs::path& p) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    throw UserError(p.string() + ": not valid JSON: " + e.what());
  }
}

double num_field(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key) || j[key].is_null()) return std::nan("");
  if (!j[key].is_number()) throw UserError(where + ": field '" + key + "' must be a number");
  return j[key].get<double>();
}

std::string fmt(const char* f, double v) {
  if (!std::isfinite(v)) return "&ndash;";
  char b[48];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

const char* kCss = R"CSS(
:root{--ink:#1d232a;--muted:#5b6570;--rule:#e3e6ea;--bg:#fbfbfc;--card:#fff}
*{box-sizing:border-box}
body{margin:0;background:var(--bg);color:var(--ink);font:15px/1.5 "Inter","Segoe UI","Helvetica Neue",Arial,sans-serif}
header{padding:28px 40px 18px;border-bottom:1px solid var(--rule);background:var(--card)}
header h1{margin:0 0 4px;font-size:24px;font-weight:650;letter-spacing:-.01em}
header p{margin:0;color:var(--muted);font-size:13px}
main{padding:8px 40px 48px;max-width:1400px}
section{margin-top:28px}
h2{font-size:18px;font-weight:620;margin:0 0 10px;padding-bottom:6px;border-bottom:1px solid var(--rule)}
h3{font-size:15px;font-weight:600;margin:14px 0 6px}
.row{display:flex;flex-wrap:wrap;gap:18px;align-items:flex-start}
.card{background:var(--card);border:1px solid var(--rule);border-radius:8px;padding:10px 12px}
.note{color:var(--muted);font-style:italic}
svg.chart{display:block;font-family:inherit}
svg .ctitle{font-size:13px;font-weight:600;fill:var(--ink)}
svg .tick{font-size:11px;fill:var(--muted)}
svg .label{font-size:12px;fill:var(--ink)}
svg .legend{font-size:11.5px;fill:var(--ink)}
svg .grid{stroke:#eceef1;stroke-width:1}
svg .axis{stroke:#9aa3ad;stroke-width:1}
svg .err{stroke:#1d232a;stroke-width:1.3;fill:none}
table{border-collapse:collapse;font-size:13px;font-variant-numeric:tabular-nums}
th,td{padding:4px 10px;text-align:right;border-bottom:1px solid var(--rule)}
th{font-weight:600;color:var(--muted)}
th:first-child,td:first-child{text-align:left}
td.sig{color:#0072B2;font-weight:600}
.strip{display:flex;gap:10px;overflow-x:auto;padding-bottom:6px}
figure.sample{margin:0;flex:0 0 auto}
figure.sample figcaption{font-size:11.5px;color:var(--muted);margin-top:2px}
.key{font-size:12.5px;color:var(--muted);margin:4px 0 8px}
.key svg{vertical-align:middle}
)CSS";

// Markers: recorded gaze = filled circle (bluish green, white ring); predicted = cross
// (vermillion, white outline). Shapes differ as well as colours. The heatmap PNG (dark = low)
// is screen-blended over the frame, so low values leave the frame as it is.
std::string gaze_true_marker(double x, double y, double r) {
  std::ostringstream s;
  s << "<circle class=\"gaze-true\" cx=\"" << x << "\" cy=\"" << y << "\" r=\"" << r
    << "\" fill=\"#009E73\" stroke=\"#fff\" stroke-width=\"" << r * 0.35 << "\"/>";
  return s.str();
}
std::string gaze_pred_marker(double x, double y, double r) {
  std::ostringstream s;
  s << "<g class=\"gaze-pred\" stroke-linecap=\"round\"><path d=\"M" << x - r << "," << y - r << "L" << x + r
    << "," << y + r << "M" << x - r << "," << y + r << "L" << x + r << "," << y - r
    << "\" stroke=\"#fff\" stroke-width=\"" << r * 0.75 << "\"/><path d=\"M" << x - r << "," << y - r << "L"
    << x + r << "," << y + r << "M" << x - r << "," << y + r << "L" << x + r << "," << y - r
    << "\" stroke=\"#D55E00\" stroke-width=\"" << r * 0.4 << "\"/></g>";
  return s.str();
}

std::string training_section(const fs::path& run) {
  std::ostringstream s;
  s << "<section id=\"training\"><h2>Predictor training</h2>";
  const fs::path p = run / "metrics.jsonl";
  const auto text = run.empty() ? std::nullopt : read_file(p);
  if (!text) {
    s << "<p class=\"note\">No " << escape(p.string()) << ".</p></section>";
    return s.str();
  }
  svg::Series train{"train", {}, {}}, val{"validation", {}, {}}, step{"loss per step", {}, {}};
  std::istringstream in(*text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = p.string() + ":" + std::to_string(n);
    const json j = parse_json(line, where);
    const std::string kind = j.value("kind", "");
    if (kind == "epoch") {
      const double e = num_field(j, "epoch", where);
      train.x.push_back(e);
      train.y.push_back(num_field(j, "train_loss", where));
      val.x.push_back(e);
      val.y.push_back(num_field(j, "val_loss", where));
    } else if (kind == "step") {
      step.x.push_back(num_field(j, "step", where));
      step.y.push_back(num_field(j, "loss", where));
    }
  }
  s << "<div class=\"row\"><div class=\"card\">"
    << svg::line_chart("plot-loss", {train, val},
                       {"Loss per epoch", "epoch", "cross-entropy", true, false, 560, 320})
    << "</div><div class=\"card\">"
    << svg::line_chart("plot-step-loss", {step},
                       {"Training loss per step", "step", "cross-entropy", false, false, 560, 320})
    << "</div></div></section>";
  return s.str();
}

std::string predictor_section(const fs::path& run) {
  std::ostringstream s;
  s << "<section id=\"predictor\"><h2>Predictor error per task</h2>";
  const fs::path p = run / "eval.json";
  const auto text = run.empty() ? std::nullopt : read_file(p);
  if (!text) {
    s << "<p class=\"note\">No " << escape(p.string()) << ".</p></section>";
    return s.str();
  }
  const json j = parse_json(*text, p);
  if (!j.contains("tasks") || !j["tasks"].is_object())
    throw UserError(p.string() + ": field 'tasks' must be an object");
  // eval.json before the test split existed has no "split": it was validation.
  const std::string split_name =
      j.contains("split") && j["split"].is_string() && j["split"] == "test" ? "held-out test" : "validation";
  s << "<p class=\"note\">Scored on the run's " << split_name << " episodes";
  if (j.contains("ema_alpha") && j["ema_alpha"].is_number())
    s << ", readout EMA alpha " << fmt("%.2f", j["ema_alpha"].get<double>());
  s << ".</p>";
  std::vector<std::string> cats;
  svg::BarSeries pred{"predictor (EMA)", {}, {}, {}}, raw{"predictor (raw)", {}, {}, {}},
      centre{"image centre", {}, {}, {}}, mean{"dataset mean", {}, {}, {}};
  std::ostringstream table;
  table << "<table><tr><th>task</th><th>frames</th><th>L2 (2160 px)</th><th>raw</th><th>L2 (224 "
           "px)</th><th>centre</th>"
           "<th>mean</th></tr>";
  auto row = [&](const std::string& name, const json& t, const std::string& where) {
    table << "<tr><td>" << escape(name) << "</td><td>" << fmt("%.0f", num_field(t, "n_frames", where))
          << "</td><td>" << fmt("%.1f", num_field(t, "l2_2160", where)) << "</td><td>"
          << fmt("%.1f", num_field(t, "l2_2160_raw", where)) << "</td><td>"
          << fmt("%.1f", num_field(t, "l2_224", where)) << "</td><td>"
          << fmt("%.1f", num_field(t, "baseline_center_l2_2160", where)) << "</td><td>"
          << fmt("%.1f", num_field(t, "baseline_mean_l2_2160", where)) << "</td></tr>";
  };
  for (const auto& [name, t] : j["tasks"].items()) {
    const std::string where = p.string() + ": tasks." + name;
    cats.push_back(name);
    pred.values.push_back(num_field(t, "l2_2160", where));
    raw.values.push_back(num_field(t, "l2_2160_raw", where));
    centre.values.push_back(num_field(t, "baseline_center_l2_2160", where));
    mean.values.push_back(num_field(t, "baseline_mean_l2_2160", where));
    row(name, t, where);
  }
  if (j.contains("mean") && j["mean"].is_object()) row("mean", j["mean"], p.string() + ": mean");
  table << "</table>";
  const int width = std::max(520, 110 + 90 * static_cast<int>(cats.size()));
  s << "<div class=\"row\"><div class=\"card\">"
    << svg::bar_chart(
           "plot-error", cats, {pred, raw, centre, mean},
           {"Gaze error, pixel L2 in the 2160-px head crop (lower is better)", "px", 0.0, width, 330})
    << "</div><div class=\"card\">" << table.str() << "</div></div>";
  // Error against the predictor's confidence (train/evaluate.h "confidence_bins"), when present.
  if (j.contains("confidence_bins")) {
    const std::string where = p.string() + ": confidence_bins";
    if (!j["confidence_bins"].is_array()) throw UserError(where + " must be an array");
    std::vector<std::string> bins;
    svg::BarSeries ema{"predictor (EMA)", {}, {}, {}}, raw_err{"predictor (raw)", {}, {}, {}};
    std::ostringstream counts;
    for (const auto& b : j["confidence_bins"]) {
      if (!b.is_object()) throw UserError(where + ": each bin must be an object");
      const double n = num_field(b, "n_frames", where);
      if (!(n > 0)) continue;
      bins.push_back(fmt("%.1f", num_field(b, "lo", where)) + "-" + fmt("%.1f", num_field(b, "hi", where)));
      ema.values.push_back(num_field(b, "l2_2160", where));
      raw_err.values.push_back(num_field(b, "l2_2160_raw", where));
      counts << (counts.tellp() > 0 ? ", " : "") << bins.back() << ": " << fmt("%.0f", n);
    }
    if (!bins.empty()) {
      s << "<div class=\"row\"><div class=\"card\">"
        << svg::bar_chart("plot-confidence", bins, {ema, raw_err},
                          {"Gaze error by predictor confidence (" + split_name + " frames)", "px", 0.0,
                           std::max(520, 110 + 70 * static_cast<int>(bins.size())), 330})
        << "<p class=\"note\">Frames per confidence bin: " << escape(counts.str()) << "</p></div></div>";
    }
  }
  s << "</section>";
  return s.str();
}

// Where the sweep table is: the explicit path (a file, or the directory `sweep-sigma --out`
// wrote), else RUN/sigma_sweep.json, else RUN/../sigma_sweep.json (RUN is one of a sweep's
// sigma_<s> runs). Empty when none exists.
fs::path find_sigma_sweep(const ReportInputs& in) {
  if (!in.sigma_sweep.empty()) {
    const fs::path p =
        fs::is_directory(in.sigma_sweep) ? in.sigma_sweep / "sigma_sweep.json" : in.sigma_sweep;
    if (!fs::is_regular_file(p)) throw UserError(p.string() + ": sigma sweep file not found");
    return p;
  }
  if (in.run.empty()) return {};
  for (const fs::path& p : {in.run / "sigma_sweep.json",
                            fs::absolute(in.run).lexically_normal().parent_path() / "sigma_sweep.json"}) {
    if (fs::is_regular_file(p)) return p;
  }
  return {};
}

std::string sigma_section(const ReportInputs& in) {
  const fs::path p = find_sigma_sweep(in);
  const auto text = p.empty() ? std::nullopt : read_file(p);
  if (!text) return "";
  const json j = parse_json(*text, p);
  // sweep-sigma's file: {"rows": [{"sigma", "tasks": {t: e}, "mean": e}], ...}; or the bare array.
  const json* entries = &j;
  if (j.is_object()) {
    if (!j.contains("rows") || !j["rows"].is_array())
      throw UserError(p.string() + ": expected an array 'rows'");
    entries = &j["rows"];
  } else if (!j.is_array()) {
    throw UserError(p.string() + ": expected an object with 'rows' or an array");
  }
  std::vector<std::pair<double, json>> points;  // sigma -> entry
  for (std::size_t i = 0; i < entries->size(); ++i) {
    const json& e = (*entries)[i];
    const std::string where = p.string() + ": rows[" + std::to_string(i) + "]";
    if (!e.is_object() || !e.contains("sigma") || !e["sigma"].is_number() ||
        !(e["sigma"].get<double>() > 0)) {
      throw UserError(where + ": needs a positive numeric 'sigma'");
    }
    points.emplace_back(e["sigma"].get<double>(), e);
  }
  if (points.empty()) throw UserError(p.string() + ": no rows");
  std::sort(points.begin(), points.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  svg::Series mean{"mean", {}, {}};
  std::map<std::string, svg::Series> per_task;
  for (const auto& [sigma, e] : points) {
    const std::string where = p.string() + ": sigma " + fmt("%g", sigma);
    mean.x.push_back(sigma);
    const double m = e.contains("mean") ? num_field(e, "mean", where) : num_field(e, "mean_l2_2160", where);
    if (!std::isfinite(m)) throw UserError(where + ": needs a numeric 'mean' (or 'mean_l2_2160')");
    mean.y.push_back(m);
    if (e.contains("tasks")) {
      if (!e["tasks"].is_object()) throw UserError(where + ": 'tasks' must be an object");
      for (const auto& [t, v] : e["tasks"].items()) {
        if (!v.is_number()) throw UserError(where + ": tasks." + t + " must be a number");
        auto& sr = per_task[t];
        sr.name = t;
        sr.x.push_back(sigma);
        sr.y.push_back(v.get<double>());
      }
    }
  }
  std::vector<svg::Series> all = {mean};
  for (auto& [t, sr] : per_task) all.push_back(sr);
  std::ostringstream s;
  s << "<section id=\"sigma\"><h2>Heatmap sigma sweep</h2><p class=\"note\">" << escape(p.string())
    << "</p><div class=\"card\" style=\"display:inline-block\">"
    << svg::line_chart(
           "plot-sigma", all,
           {"Pixel L2 (2160 px) against target sigma", "sigma (grid cells)", "px", true, false, 620, 320})
    << "</div></section>";
  return s.str();
}

std::string anticipation_section(const ReportInputs& in) {
  std::ostringstream s;
  s << "<section id=\"anticipation\"><h2>Gaze anticipation</h2>";
  if (in.leads.empty()) {
    s << "<p class=\"note\">"
      << escape(in.anticipation_note.empty() ? "No anticipation analysis." : in.anticipation_note)
      << "</p></section>";
    return s.str();
  }
  const auto summary = summarize_leads(in.leads);
  s << "<div class=\"row\">";
  for (LeadKind kind : {LeadKind::kMovement, LeadKind::kGrasp, LeadKind::kRelease}) {
    std::map<std::string, svg::Series> by_task;
    std::vector<std::string> order;
    for (const auto& l : in.leads) {
      if (l.kind != kind || !l.lead_ms) continue;
      if (!by_task.count(l.task)) order.push_back(l.task);
      auto& sr = by_task[l.task];
      sr.name = l.task;
      sr.y.push_back(*l.lead_ms);
    }
    if (order.empty()) continue;
    std::vector<svg::Series> series;
    for (const auto& t : order) series.push_back(by_task[t]);
    const std::string title =
        std::string("Gaze lead before ") + (kind == LeadKind::kMovement ? "arm-movement onset"
                                            : kind == LeadKind::kGrasp  ? "gripper closure (next object)"
                                                                        : "gripper opening (placement)");
    s << "<div class=\"card\">"
      << svg::histogram(std::string("plot-anticipation-") + lead_kind_name(kind), series,
                        {title, "lead (ms)", 20, 440, 270})
      << "</div>";
  }
  s << "</div><table><tr><th>task</th><th>event</th><th>n</th><th>excluded</th><th>mean (ms)</th><th>median "
       "(ms)</th></tr>";
  for (const auto& r : summary) {
    s << "<tr><td>" << escape(r.task) << "</td><td>" << lead_kind_name(r.kind) << "</td><td>" << r.n
      << "</td><td>" << r.excluded << "</td><td>" << fmt("%.0f", r.mean_ms) << "</td><td>"
      << fmt("%.0f", r.median_ms) << "</td></tr>";
  }
  s << "</table></section>";
  return s.str();
}

std::string rollouts_section(const ReportInputs& in) {
  if (!in.rollouts) return "";
  const RolloutTables& t = *in.rollouts;
  std::ostringstream s;
  s << "<section id=\"rollouts\"><h2>Policy rollouts</h2>";
  std::vector<std::string> cats = t.tasks;
  bool pooled = false;
  for (const auto& r : t.rates) pooled = pooled || r.task == kPooledTask;
  if (pooled) cats.push_back(kPooledTask);
  std::vector<svg::BarSeries> series;
  std::map<std::pair<std::string, std::string>, const RateRow*> cell;
  for (const auto& r : t.rates) cell[{r.method, r.task}] = &r;
  for (const auto& m : t.methods) {
    svg::BarSeries b{m, {}, {}, {}};
    for (const auto& c : cats) {
      auto it = cell.find({m, c});
      b.values.push_back(it == cell.end() ? std::nan("") : it->second->rate);
      b.err_low.push_back(it == cell.end() ? std::nan("") : it->second->wilson_low);
      b.err_high.push_back(it == cell.end() ? std::nan("") : it->second->wilson_high);
    }
    series.push_back(b);
  }
  const int width = std::max(560, 120 + static_cast<int>(cats.size() * (30 + 22 * t.methods.size())));
  s << "<div class=\"card\" style=\"display:inline-block\">"
    << svg::bar_chart("plot-rollouts", cats, series,
                      {"Success rate with Wilson 95% intervals", "success (%)", 100.0, width, 330})
    << "</div><h3>Success rate, % [Wilson 95% CI]</h3><table><tr><th>task</th>";
  for (const auto& m : t.methods) s << "<th>" << escape(m) << "</th>";
  s << "</tr>";
  for (const auto& c : cats) {
    s << "<tr><td>" << escape(c) << "</td>";
    for (const auto& m : t.methods) {
      auto it = cell.find({m, c});
      if (it == cell.end()) {
        s << "<td>&ndash;</td>";
      } else {
        const RateRow& r = *it->second;
        s << "<td>" << fmt("%.1f", r.rate) << " [" << fmt("%.1f", r.wilson_low) << ", "
          << fmt("%.1f", r.wilson_high) << "] <span class=\"note\">n=" << r.n << "</span></td>";
      }
    }
    s << "</tr>";
  }
  s << "</table>";
  if (!t.comparisons.empty()) {
    s << "<h3>Change over " << escape(t.comparisons.front().baseline)
      << "</h3><table><tr><th>method</th><th>task</th><th>&Delta; (points)</th><th>Fisher p (two-sided)</th>"
         "<th>headroom gain</th></tr>";
    for (const auto& c : t.comparisons) {
      s << "<tr><td>" << escape(c.method) << "</td><td>" << escape(c.task) << "</td><td>"
        << fmt("%+.1f", c.delta_pts) << "</td><td" << (c.p_fisher < 0.05 ? " class=\"sig\"" : "") << ">"
        << (c.p_fisher < 1e-3 ? fmt("%.1e", c.p_fisher) : fmt("%.3f", c.p_fisher)) << "</td><td>"
        << fmt("%.0f%%", c.headroom_gain) << "</td></tr>";
    }
    s << "</table><p class=\"key\">Blue p-values: p &lt; 0.05.</p>";
  }
  if (!t.stages.empty()) {
    std::map<std::string, std::vector<svg::Series>> by_task;
    std::vector<std::string> order;
    for (const auto& st : t.stages) {
      if (!by_task.count(st.task)) order.push_back(st.task);
      svg::Series sr{st.method, {}, st.reached_pct};
      for (std::size_t k = 0; k < st.reached_pct.size(); ++k) sr.x.push_back(static_cast<double>(k + 1));
      by_task[st.task].push_back(sr);
    }
    s << "<h3>Stage-wise success</h3><div class=\"row\">";
    int i = 0;
    for (const auto& task : order) {
      s << "<div class=\"card\">"
        << svg::line_chart("plot-stages-" + std::to_string(i++), by_task[task],
                           {"Reached at least stage k: " + task, "stage k", "rollouts (%)", true, false, 480,
                            300, 0.0, 100.0})
        << "</div>";
    }
    s << "</div>";
  }
  s << "</section>";
  return s.str();
}

std::string samples_section(const ReportInputs& in) {
  std::ostringstream s;
  s << "<section id=\"samples\"><h2>Sample frames</h2>";
  const fs::path p = in.run / "eval_samples.json";
  const auto text = in.run.empty() ? std::nullopt : read_file(p);
  if (!text) {
    s << "<p class=\"note\">No " << escape(p.string()) << ".</p></section>";
    return s.str();
  }
  const json j = parse_json(*text, p);
  if (!j.is_array()) throw UserError(p.string() + ": expected an array of samples");
  s << "<p class=\"key\"><svg width=\"16\" height=\"16\" viewBox=\"0 0 16 16\">" << gaze_true_marker(8, 8, 5)
    << "</svg> recorded gaze &nbsp; <svg width=\"16\" height=\"16\" viewBox=\"0 0 16 16\">"
    << gaze_pred_marker(8, 8, 5)
    << "</svg> predicted gaze &nbsp; glow: predicted heatmap (screen-blended over the frame)</p>";
  std::map<std::string, int> shown;
  std::vector<std::string> order;
  std::map<std::string, std::string> strips;
  int index = 0;
  for (const auto& e : j) {
    const std::string where = p.string() + ": sample " + std::to_string(index++);
    if (!e.is_object()) throw UserError(where + ": expected an object");
    const std::string task = e.value("task", "");
    if (shown[task] >= in.samples_per_task) continue;
    auto load = [&](const char* key) -> std::optional<std::string> {
      if (!e.contains(key) || !e[key].is_string()) return std::nullopt;
      const fs::path f = in.run / e[key].get<std::string>();
      auto bytes = read_file(f);
      if (!bytes) throw UserError(where + ": field '" + key + "': cannot read " + f.string());
      png_size(*bytes, f.string());
      return bytes;
    };
    const auto image = load("image");
    if (!image) throw UserError(where + ": field 'image' (a PNG path) is required");
    const auto heat = load("heatmap");
    const auto [w, h] = png_size(*image, e["image"].get<std::string>());
    auto point = [&](const char* key) -> std::optional<std::pair<double, double>> {
      if (!e.contains(key)) return std::nullopt;
      const auto& v = e[key];
      if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number()) {
        throw UserError(where + ": field '" + key + "' must be [x, y]");
      }
      return std::pair{v[0].get<double>(), v[1].get<double>()};
    };
    const auto gt = point("gaze_true");
    const auto gp = point("gaze_pred");
    const double show = 200.0;
    const double r = std::max(2.5, w * 0.034);
    std::ostringstream f;
    f << "<figure class=\"sample\"><svg class=\"frame\" width=\"" << show << "\" height=\"" << show * h / w
      << "\" viewBox=\"0 0 " << w << " " << h << "\" xmlns=\"http://www.w3.org/2000/svg\"><image width=\""
      << w << "\" height=\"" << h << "\" href=\"data:image/png;base64," << base64_encode(*image) << "\"/>";
    if (heat) {
      f << "<image class=\"heat\" width=\"" << w << "\" height=\"" << h
        << "\" opacity=\"0.9\" style=\"mix-blend-mode:screen\" preserveAspectRatio=\"none\" "
        << "href=\"data:image/png;base64," << base64_encode(*heat) << "\"/>";
    }
    if (gt) f << gaze_true_marker(gt->first, gt->second, r);
    if (gp) f << gaze_pred_marker(gp->first, gp->second, r);
    std::string caption = "ep " + std::to_string(e.value("episode", 0)) + ", frame " +
                          std::to_string(e.value("frame_index", 0));
    if (gt && gp) {
      const double err = std::hypot(gt->first - gp->first, gt->second - gp->second) * 2160.0 / w;
      caption += ", error " + fmt("%.0f", err) + " px (2160)";
    }
    f << "</svg><figcaption>" << escape(caption) << "</figcaption></figure>";
    if (!shown.count(task) || shown[task] == 0) order.push_back(task);
    ++shown[task];
    strips[task] += f.str();
  }
  for (const auto& task : order) {
    s << "<h3>" << escape(task.empty() ? "(no task)" : task) << "</h3><div class=\"strip\">" << strips[task]
      << "</div>";
  }
  s << "</section>";
  return s.str();
}

}  // namespace

std::string base64_encode(const std::string& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) |
                       (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += k[v >> 18];
    out += k[(v >> 12) & 63];
    out += k[(v >> 6) & 63];
    out += k[v & 63];
  }
  if (i < bytes.size()) {
    unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += k[v >> 18];
    out += k[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? k[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::pair<int, int> png_size(const std::string& b, const std::string& source) {
  static const std::string kSig = "\x89PNG\r\n\x1a\n";
  if (b.size() < 24 || b.compare(0, 8, kSig) != 0 || b.compare(12, 4, "IHDR") != 0) {
    throw UserError(source + ": not a PNG file");
  }
  auto be32 = [&](std::size_t o) {
    return (static_cast<unsigned char>(b[o]) << 24) | (static_cast<unsigned char>(b[o + 1]) << 16) |
           (static_cast<unsigned char>(b[o + 2]) << 8) | static_cast<unsigned char>(b[o + 3]);
  };
  const int w = static_cast<int>(be32(16)), h = static_cast<int>(be32(20));
  if (w <= 0 || h <= 0) throw UserError(source + ": PNG has an empty size");
  return {w, h};
}

std::string render_report(const ReportInputs& in) {
  std::ostringstream s;
  s << "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" "
       "content=\"width=device-width,initial-scale=1\"><title>gazeprompt report</title><style>"
    << kCss << "</style></head><body><header><h1>gazeprompt report</h1><p>run: "
    << escape(in.run.empty() ? "(none)" : in.run.string())
    << " &middot; dataset: " << escape(in.dataset_label.empty() ? "(none)" : in.dataset_label)
    << "</p></header><main>";
  s << training_section(in.run) << predictor_section(in.run) << samples_section(in) << sigma_section(in)
    << anticipation_section(in) << rollouts_section(in);
  s << "</main></body></html>\n";
  return s.str();
}

}  // namespace gp::analysis
