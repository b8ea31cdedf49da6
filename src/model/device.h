#pragma once
// The one place that turns a device name into a torch device (every --device flag: serve, eval,
// policy-serve, encode, cue-check), picks the default device of training and evaluation, and
// the precision inference runs in.
#include <torch/types.h>

#include <string>

namespace gp::model {

// "cpu" | "cuda" | "cuda:N" -> a torch device; gp::UserError naming the value otherwise, or
// when CUDA is asked for but not available.
torch::Device parse_device(const std::string& device);

// CUDA when available, else CPU.
torch::Device default_device();

// The precision inference runs in on `device` (streaming step, evaluation, feature
// extraction): bfloat16 when `allow_bf16` and the device has fast bf16 matrix units (every CUDA
// device; a CPU with AMX-BF16 or AVX512-BF16, core/cpu_features.h), float32 otherwise.
// `allow_bf16 = false` is every command's `--fp32`.
torch::Dtype inference_dtype(torch::Device device, bool allow_bf16 = true);

// "fp32" / "bf16" (other dtypes: torch's name), and back; parse_dtype throws gp::UserError
// naming `what` and the value for anything but "fp32" and "bf16".
std::string dtype_name(torch::Dtype dtype);
torch::Dtype parse_dtype(const std::string& name, const std::string& what);

// What runs the matrix products for `device` and `dtype`, for logs and `gazeprompt info`:
// "cpu fp32", "cpu bf16 (oneDNN, avx512_bf16)", "cpu bf16 (oneDNN + packed AMX GEMMs, amx_bf16)"
// (the vision tower on model/packed_linear.h), "cuda bf16", ...
std::string kernels_description(torch::Device device, torch::Dtype dtype);

}  // namespace gp::model
