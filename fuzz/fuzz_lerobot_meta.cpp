// LeRobot metadata (io/lerobot.h): an input is meta/info.json, then optionally (after a "===="
// line each) meta/episodes.jsonl and meta/tasks.jsonl (the v2.1 layout); the dataset is opened
// without checking data files, then summarised the way `info` starts.
#include "core/error.h"
#include "fuzz_common.h"
#include "io/lerobot.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto dir = gp::fuzz::scratch_dir("lerobot_meta");
  std::filesystem::remove_all(dir / "meta");
  const auto parts = gp::fuzz::split_parts(gp::fuzz::as_text(data, size));
  const char* names[] = {"info.json", "episodes.jsonl", "tasks.jsonl"};
  for (std::size_t i = 0; i < parts.size() && i < 3; ++i)
    gp::fuzz::write_file(dir / "meta" / names[i], parts[i]);
  try {
    const auto ds = gp::io::LeRobotDataset::open(dir, false);
    for (std::int64_t e = 0; e < ds.num_episodes(); ++e) (void)ds.episode(e);
    (void)ds.cameras();
  } catch (const gp::UserError&) {
  }
  return 0;
}
