// .npy attention maps (analysis/npy.h).
#include "analysis/npy.h"
#include "core/error.h"
#include "fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    gp::analysis::parse_npy(std::string(gp::fuzz::as_text(data, size)), "fuzz.npy");
  } catch (const gp::UserError&) {
  }
  return 0;
}
