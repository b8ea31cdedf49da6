// safetensors header (model/safetensors.h): the 8-byte length, the JSON header, offsets.
#include <span>

#include "core/error.h"
#include "fuzz_common.h"
#include "model/safetensors.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    gp::model::SafetensorsFile f(std::vector<std::uint8_t>(data, data + size), "fuzz");
    for (const auto& t : f.header().tensors) (void)t;
  } catch (const gp::UserError&) {
  }
  return 0;
}
