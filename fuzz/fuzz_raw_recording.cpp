// Raw VR recordings (prompt/raw_recording.h): an input is recording.json, then optionally
// (after a "====" line each) episode_000000/gaze.jsonl and episode_000000/robot.jsonl; a valid
// calibration.json is provided. The recording is opened and its first episode's streams read.
#include "core/error.h"
#include "fuzz_common.h"
#include "prompt/calibration.h"
#include "prompt/raw_recording.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto dir = gp::fuzz::scratch_dir("raw_recording");
  static const std::string calibration =
      gp::prompt::calibration_to_json(gp::prompt::sim_calibration(224)).dump();
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  gp::fuzz::write_file(dir / "calibration.json", calibration);
  const auto parts = gp::fuzz::split_parts(gp::fuzz::as_text(data, size));
  const char* names[] = {"recording.json", "episode_000000/gaze.jsonl", "episode_000000/robot.jsonl"};
  for (std::size_t i = 0; i < parts.size() && i < 3; ++i) gp::fuzz::write_file(dir / names[i], parts[i]);
  try {
    const auto rec = gp::prompt::open_raw_recording(dir);
    if (!rec.episodes.empty()) {
      (void)gp::prompt::read_gaze(rec, rec.episodes.front());
      (void)gp::prompt::read_robot(rec, rec.episodes.front());
    }
  } catch (const gp::UserError&) {
  }
  return 0;
}
