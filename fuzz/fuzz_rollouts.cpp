// rollouts CSV (analysis/rollouts.h), then the tables built from what parsed.
#include "analysis/rollouts.h"
#include "core/error.h"
#include "fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto rollouts =
        gp::analysis::parse_rollouts_csv(std::string(gp::fuzz::as_text(data, size)), "fuzz.csv");
    const auto tables = gp::analysis::summarize_rollouts(rollouts, std::nullopt);
    (void)gp::analysis::format_tables(tables);
  } catch (const gp::UserError&) {
  }
  return 0;
}
