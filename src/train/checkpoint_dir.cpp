#include "train/checkpoint_dir.h"

#include <fstream>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "model/module_weights.h"

namespace gp::train {

void save_checkpoint_dir(const std::filesystem::path& out, const torch::nn::Module& module,
                         torch::optim::Optimizer& optimizer, const nlohmann::json& state,
                         const std::string& weights_name, const std::string& what) {
  const auto dst = out / "checkpoint";
  const auto old = out / "checkpoint.old";  // the previous checkpoint while the new one moves in
  remove_stale_temps(dst);
  const auto tmp = temp_path_for(dst);
  try {
    std::filesystem::create_directories(tmp);
    model::save_module_weights(module, tmp / weights_name, what);
    torch::save(optimizer, (tmp / "optim.pt").string());
    torch::save(at::detail::getDefaultCPUGenerator().get_state(), (tmp / "rng.pt").string());
    write_json_atomic(tmp / "state.json", state);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove_all(tmp, ec);
    throw;
  }
  // A folder cannot be renamed over a non-empty one: the old checkpoint steps aside first, and
  // a kill between the two renames leaves checkpoint.old, which loading falls back to.
  std::filesystem::remove_all(old);
  if (std::filesystem::exists(dst)) std::filesystem::rename(dst, old);
  commit_temp(tmp, dst);
  std::filesystem::remove_all(old);
}

bool has_checkpoint_dir(const std::filesystem::path& out) {
  return std::filesystem::exists(out / "checkpoint" / "state.json") ||
         std::filesystem::exists(out / "checkpoint.old" / "state.json");
}

nlohmann::json load_checkpoint_dir(const std::filesystem::path& out, torch::nn::Module& module,
                                   torch::optim::Optimizer& optimizer, const std::string& weights_name,
                                   const std::string& what) {
  auto dir = out / "checkpoint";
  if (!std::filesystem::exists(dir / "state.json") &&
      std::filesystem::exists(out / "checkpoint.old" / "state.json"))
    dir = out / "checkpoint.old";
  if (!std::filesystem::exists(dir / "state.json"))
    throw UserError((out / "checkpoint").string() + ": no checkpoint to resume from");
  auto state = read_json_file(dir / "state.json");
  model::load_module_weights(module, dir / weights_name, what);
  try {
    torch::load(optimizer, (dir / "optim.pt").string());
    torch::Tensor rng;
    torch::load(rng, (dir / "rng.pt").string());
    auto gen = at::detail::getDefaultCPUGenerator();
    gen.set_state(rng);
  } catch (const c10::Error& e) {
    throw UserError(dir.string() +
                    ": cannot read the optimiser or generator state: " + e.what_without_backtrace());
  }
  return state;
}

void truncate_metrics(const std::filesystem::path& path, int epochs_done, std::int64_t steps) {
  std::ifstream in(path);
  if (!in) return;
  std::vector<std::string> keep;
  std::string line;
  while (std::getline(in, line)) {
    try {
      auto j = nlohmann::json::parse(line);
      const auto kind = j.value("kind", "");
      if ((kind == "step" && j.value("step", std::int64_t{0}) < steps) ||
          (kind == "epoch" && j.value("epoch", 0) < epochs_done))
        keep.push_back(line);
    } catch (const std::exception&) {
    }
  }
  in.close();
  std::string all;
  for (const auto& l : keep) all += l + "\n";
  write_text_atomic(path, all);
}

}  // namespace gp::train
