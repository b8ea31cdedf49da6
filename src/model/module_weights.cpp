#include "model/module_weights.h"

#include <unistd.h>

#include <system_error>

#include "core/error.h"
#include "core/files.h"

namespace gp::model {

void save_module_weights(const torch::nn::Module& module, const std::filesystem::path& path,
                         const std::string& what) {
  torch::serialize::OutputArchive archive;
  for (const auto& item : module.named_parameters()) archive.write(item.key(), item.value());
  for (const auto& item : module.named_buffers()) archive.write(item.key(), item.value(), true);
  try {
    write_atomic(path, [&](const std::filesystem::path& tmp) { archive.save_to(tmp.string()); });
  } catch (const UserError&) {
    throw;
  } catch (const std::exception& e) {
    throw UserError(path.string() + ": cannot write " + what + ": " + e.what());
  }
}

void load_module_weights(torch::nn::Module& module, const std::filesystem::path& path,
                         const std::string& what) {
  if (!std::filesystem::exists(path)) throw UserError(path.string() + ": " + what + " not found");
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path.string());
  } catch (const std::exception& e) {
    throw UserError(path.string() + ": cannot read " + what + ": " + e.what());
  }
  torch::NoGradGuard no_grad;
  for (auto& item : module.named_parameters()) {
    torch::Tensor t;
    if (!archive.try_read(item.key(), t))
      throw UserError(path.string() + ": " + what + " lack '" + item.key() + "'");
    if (t.sizes() != item.value().sizes())
      throw UserError(path.string() + ": '" + item.key() + "' has shape " + std::to_string(t.numel()) +
                      " elements, the configuration expects " + std::to_string(item.value().numel()));
    item.value().copy_(t);
  }
}

}  // namespace gp::model
