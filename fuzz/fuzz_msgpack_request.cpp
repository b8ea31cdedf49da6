// msgpack-numpy request frames through serve's request handler (serve/processor.h): decode,
// the head image checks, a colour-blob cue and the in-place crosshair; then the response path.
#include <memory>
#include <string>

#include "core/cue.h"
#include "core/error.h"
#include "fuzz_common.h"
#include "serve/processor.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static gp::serve::RequestProcessor processor(
      gp::serve::ProcessorOptions{"images/cam_high", gp::serve::ImageLayout::kAuto, 0.0, {}},
      gp::make_position_cue("current"));
  std::string frame(gp::fuzz::as_text(data, size));
  try {
    const auto step = processor.process_request(frame.data(), frame.size(), 0.0);
    (void)processor.process_response(frame, step, 0.0, 0.0);
  } catch (const gp::UserError&) {
  }
  return 0;
}
