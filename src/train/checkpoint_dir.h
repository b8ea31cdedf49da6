#pragma once
// A training run's resumable checkpoint: RUN/checkpoint/ holding the module's weights
// (`weights_name`), the optimiser (optim.pt), the CPU generator state (rng.pt) and state.json,
// replaced as a whole: written to a core/files.h temporary, the old one moved to checkpoint.old/, the new
// one renamed into place, then checkpoint.old/ removed. A kill at any point leaves checkpoint/ or
// checkpoint.old/ complete, and load_checkpoint_dir() takes whichever is.
// Also: the metrics.jsonl lines to keep when resuming.
#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace gp::train {

void save_checkpoint_dir(const std::filesystem::path& run_dir, const torch::nn::Module& module,
                         torch::optim::Optimizer& optimizer, const nlohmann::json& state,
                         const std::string& weights_name, const std::string& what);
// Restores module, optimiser and the CPU generator; returns state.json. gp::UserError naming
// RUN/checkpoint when there is none.
nlohmann::json load_checkpoint_dir(const std::filesystem::path& run_dir, torch::nn::Module& module,
                                   torch::optim::Optimizer& optimizer, const std::string& weights_name,
                                   const std::string& what);
bool has_checkpoint_dir(const std::filesystem::path& run_dir);

// Keeps the lines of RUN/metrics.jsonl written up to a checkpoint: {"kind":"step"} lines with
// step < steps and {"kind":"epoch"} lines with epoch < epochs_done (a killed epoch's are dropped).
void truncate_metrics(const std::filesystem::path& path, int epochs_done, std::int64_t steps);

}  // namespace gp::train
