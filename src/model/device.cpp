#include "model/device.h"

#include <torch/cuda.h>

#include "core/cpu_features.h"
#include "core/error.h"
#include "model/packed_linear.h"

namespace gp::model {

torch::Device parse_device(const std::string& device) {
  if (device == "cpu") return torch::kCPU;
  if (device.rfind("cuda", 0) == 0) {
    if (!torch::cuda::is_available()) throw UserError("--device " + device + ": CUDA is not available here");
    try {
      return torch::Device(device);
    } catch (const std::exception&) {
      throw UserError("--device '" + device + "': expected cpu, cuda or cuda:N");
    }
  }
  throw UserError("--device '" + device + "': expected cpu, cuda or cuda:N");
}

torch::Device default_device() {
  return torch::cuda::is_available() ? torch::Device(torch::kCUDA) : torch::Device(torch::kCPU);
}

torch::Dtype inference_dtype(torch::Device device, bool allow_bf16) {
  if (!allow_bf16) return torch::kFloat32;
  if (device.is_cuda() || cpu_features().fast_bf16()) return torch::kBFloat16;
  return torch::kFloat32;
}

std::string dtype_name(torch::Dtype dtype) {
  if (dtype == torch::kFloat32) return "fp32";
  if (dtype == torch::kBFloat16) return "bf16";
  return c10::toString(dtype);
}

torch::Dtype parse_dtype(const std::string& name, const std::string& what) {
  if (name == "fp32") return torch::kFloat32;
  if (name == "bf16") return torch::kBFloat16;
  throw UserError(what + ": expected \"fp32\" or \"bf16\", got \"" + name + "\"");
}

std::string kernels_description(torch::Device device, torch::Dtype dtype) {
  const std::string precision = dtype_name(dtype);
  if (device.is_cuda()) return "cuda " + precision;
  if (dtype == torch::kBFloat16) {
    // The vision tower's products run on PackedLinear where it is supported (model/clip_fast.h).
    const std::string gemm = PackedLinear::supported() ? "oneDNN + packed AMX GEMMs" : "oneDNN";
    return "cpu bf16 (" + gemm + ", " + cpu_features().bf16_unit() + ")";
  }
  return "cpu " + precision;
}

}  // namespace gp::model
