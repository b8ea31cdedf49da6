#pragma once
// Sigma sweep (paper app:sigma, tab:sigma): one training run per sigma from the same seed and
// data (sharing the feature cache), each evaluated on its validation episodes.
//   OUT/sigma_<s>/        the runs (run.json, model.pt, eval.json, ...)
//   OUT/sigma_sweep.json  {"sigmas": [...], "columns": [task ids in table order],
//                          "rows": [{"sigma", "tasks": {task: l2_2160}, "mean"}], "best_sigma"}
//   OUT/sigma_sweep.md    a markdown table shaped like tab:sigma (Catch, Insert, Bowls, Cubes,
//                         Bus, Towel, Mean for t6, t5, t1, t2, t3, t4; other task ids follow),
//                         best value per column in bold.
#include <filesystem>
#include <string>
#include <vector>

// GCC 12 reports a false -Wnull-dereference inside nlohmann-json's basic_json::value() once it
// is inlined here (json.hpp's `return m_type;`); it fails -DGP_WERROR=ON builds. Diagnostic
// pragmas act by source location, so ignoring it around this first inclusion silences only
// nlohmann-json's own lines.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <nlohmann/json.hpp>
#pragma GCC diagnostic pop

#include "train/encoder_choice.h"
#include "train/trainer.h"

namespace gp::train {

nlohmann::json sweep_sigma(const std::filesystem::path& dataset, const std::filesystem::path& out,
                           const std::vector<double>& sigmas, const EncoderChoice& encoder,
                           TrainOptions base);

// The sweep JSON from its rows [{"sigma", "tasks": {task: l2_2160}, "mean"}] (in sweep order):
// adds "sigmas", "columns", "best_sigma" and "dataset". Throws gp::UserError for no rows.
nlohmann::json sigma_sweep_table(const nlohmann::json& rows, const std::string& dataset);

// Writes OUT/sigma_sweep.json and OUT/sigma_sweep.md (atomically), the files `report` reads.
void write_sigma_sweep(const std::filesystem::path& out, const nlohmann::json& sweep);

// The markdown table of a sweep JSON.
std::string sigma_table_markdown(const nlohmann::json& sweep);

}  // namespace gp::train
