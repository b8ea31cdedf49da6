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
#include <vector>

#include <nlohmann/json.hpp>

#include "train/encoder_choice.h"
#include "train/trainer.h"

namespace gp::train {

nlohmann::json sweep_sigma(const std::filesystem::path& dataset, const std::filesystem::path& out,
                           const std::vector<double>& sigmas, const EncoderChoice& encoder, TrainOptions base);

// The markdown table of a sweep JSON.
std::string sigma_table_markdown(const nlohmann::json& sweep);

}  // namespace gp::train
