#pragma once
// Weights of any torch module as a flat name -> tensor archive (torch::serialize format): the
// predictor head's model.pt and the policy's model.pt.
#include <torch/torch.h>

#include <filesystem>
#include <string>

namespace gp::model {

// Parameters and buffers, written to a temporary file and renamed into place.
// `what` names the weights in errors ("predictor weights").
void save_module_weights(const torch::nn::Module& module, const std::filesystem::path& path,
                         const std::string& what);
// Every parameter must be present with its shape; gp::UserError naming the file otherwise.
void load_module_weights(torch::nn::Module& module, const std::filesystem::path& path,
                         const std::string& what);

}  // namespace gp::model
