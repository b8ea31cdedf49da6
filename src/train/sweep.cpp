#include "train/sweep.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "core/error.h"
#include "core/json_file.h"
#include "model/device.h"
#include "train/evaluate.h"

namespace gp::train {
namespace {

const std::vector<std::pair<std::string, std::string>> kPaperColumns = {
    {"t6", "Catch"}, {"t5", "Insert"}, {"t1", "Bowls"}, {"t2", "Cubes"}, {"t3", "Bus"}, {"t4", "Towel"}};

std::string sigma_name(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", s);
  return buf;
}

}  // namespace

nlohmann::json sweep_sigma(const std::filesystem::path& dataset, const std::filesystem::path& out,
                           const std::vector<double>& sigmas, const EncoderChoice& encoder,
                           TrainOptions base) {
  if (sigmas.empty()) throw UserError("--sigmas: need at least one value");
  for (double s : sigmas)
    if (!(s > 0)) throw UserError("--sigmas: every sigma must be > 0, got " + sigma_name(s));
  auto source = open_lerobot_gaze(dataset);
  std::filesystem::create_directories(out);
  if (base.cache_dir.empty()) base.cache_dir = out / "feature-cache";
  nlohmann::json rows = nlohmann::json::array();
  for (double s : sigmas) {
    auto o = base;
    o.sigma = s;
    o.out = out / ("sigma_" + sigma_name(s));
    o.dataset = std::filesystem::absolute(dataset).string();
    std::unique_ptr<model::FrozenEncoders> enc;
    o.encoder_json = prepare_encoders(encoder, o.out, model::default_device(), enc);
    std::fprintf(stderr, "sweep-sigma: sigma %s -> %s\n", sigma_name(s).c_str(), o.out.c_str());
    train_predictor(*source, *enc, o);
    enc.reset();
    auto run = model::load_predictor_run(o.out, model::default_device());
    EvalOptions eo;
    eo.cache_dir = base.cache_dir;
    eo.dataset = o.dataset;
    auto ev = evaluate_predictor(run, *source, eo);
    nlohmann::json tasks = nlohmann::json::object();
    for (const auto& [task, t] : ev["tasks"].items()) tasks[task] = t["l2_2160"];
    rows.push_back({{"sigma", s}, {"tasks", tasks}, {"mean", ev["mean"]["l2_2160"]}});
  }
  const auto sweep = sigma_sweep_table(rows, std::filesystem::absolute(dataset).string());
  write_sigma_sweep(out, sweep);
  return sweep;
}

nlohmann::json sigma_sweep_table(const nlohmann::json& rows, const std::string& dataset) {
  if (!rows.is_array() || rows.empty()) throw UserError("sigma sweep: no rows");
  std::vector<std::string> columns;
  std::vector<double> sigmas;
  for (const auto& [id, name] : kPaperColumns)
    if (rows[0]["tasks"].contains(id)) columns.push_back(id);
  for (const auto& [task, v] : rows[0]["tasks"].items())
    if (std::find(columns.begin(), columns.end(), task) == columns.end()) columns.push_back(task);
  double best = INFINITY, best_sigma = rows[0]["sigma"].get<double>();
  for (const auto& r : rows) {
    sigmas.push_back(r["sigma"].get<double>());
    if (r["mean"].get<double>() < best) {
      best = r["mean"];
      best_sigma = r["sigma"];
    }
  }
  return {{"sigmas", sigmas},
          {"columns", columns},
          {"rows", rows},
          {"best_sigma", best_sigma},
          {"dataset", dataset}};
}

void write_sigma_sweep(const std::filesystem::path& out, const nlohmann::json& sweep) {
  write_json_atomic(out / "sigma_sweep.json", sweep);
  write_text_atomic(out / "sigma_sweep.md", sigma_table_markdown(sweep));
}

std::string sigma_table_markdown(const nlohmann::json& sweep) {
  std::map<std::string, std::string> names(kPaperColumns.begin(), kPaperColumns.end());
  std::vector<std::string> cols = sweep["columns"].get<std::vector<std::string>>();
  cols.push_back("mean");
  std::map<std::string, double> best;
  for (const auto& r : sweep["rows"])
    for (const auto& c : cols) {
      const double v = c == "mean" ? r["mean"].get<double>() : r["tasks"].value(c, INFINITY);
      if (!best.count(c) || v < best[c]) best[c] = v;
    }
  std::ostringstream md;
  md << "| sigma |";
  for (const auto& c : cols)
    md << " " << (c == "mean" ? "Mean" : names.count(c) ? names[c] + " (" + c + ")" : c) << " |";
  md << "\n|---|";
  for (std::size_t i = 0; i < cols.size(); ++i) md << "---:|";
  md << "\n";
  for (const auto& r : sweep["rows"]) {
    md << "| " << sigma_name(r["sigma"].get<double>()) << " |";
    for (const auto& c : cols) {
      const double v = c == "mean" ? r["mean"].get<double>() : r["tasks"].value(c, NAN);
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.1f", v);
      md << " " << (v == best[c] ? "**" + std::string(buf) + "**" : std::string(buf)) << " |";
    }
    md << "\n";
  }
  md << "\nPixel-L2 in 2160-px head-crop units, causal EMA (alpha 0.2) + 3x3 soft-argmax, validation "
        "episodes.\n";
  return md.str();
}

}  // namespace gp::train
