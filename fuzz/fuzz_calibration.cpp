// calibration JSON (prompt/calibration.h).
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "fuzz_common.h"
#include "prompt/calibration.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto j = nlohmann::json::parse(gp::fuzz::as_text(data, size), nullptr, false);
  if (j.is_discarded()) return 0;  // not JSON: the loader reports that before this parser runs
  try {
    const auto c = gp::prompt::calibration_from_json(j, "fuzz.json");
    (void)gp::prompt::calibration_to_json(c);
  } catch (const gp::UserError&) {
  }
  return 0;
}
