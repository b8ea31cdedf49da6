#pragma once
// The one place that turns a device name into a torch device (every --device flag: serve, eval,
// policy-serve, encode, cue-check) and picks the default device of training and evaluation.
#include <torch/types.h>

#include <string>

namespace gp::model {

// "cpu" | "cuda" | "cuda:N" -> a torch device; gp::UserError naming the value otherwise, or
// when CUDA is asked for but not available.
torch::Device parse_device(const std::string& device);

// CUDA when available, else CPU.
torch::Device default_device();

}  // namespace gp::model
