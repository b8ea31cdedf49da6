#include "model/device.h"

#include <torch/cuda.h>

#include "core/error.h"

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

}  // namespace gp::model
