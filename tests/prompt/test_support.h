#pragma once
// Tiny synthetic LeRobot datasets for the prompt tests (written with the real io writer).

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"

namespace gp::prompt::testing {

struct TinyEpisode {
  std::vector<Vec2> gaze_raw;  // view pixels
  std::vector<bool> gaze_valid;
};

// A temporary directory removed at destruction.
struct TempDir {
  std::filesystem::path path;
  TempDir();
  ~TempDir();
};

// Writes a dataset with observation.state/action [4], observation.gaze(+_valid, _raw) and
// cameras observation.images.cam_high (size x size) and observation.images.cam_left_wrist
// (32x24), H.264. A moving orange disc (RGB 250,120,30: hue 24.5 degrees, inside the colour-blob
// detector's default 8-35) is drawn at the gaze point of each head frame.
// How many of `target`'s temporaries (core/files.h temp_path_for) are left beside it.
int temporaries_of(const std::filesystem::path& target);

std::vector<TinyEpisode> write_tiny_dataset(const std::filesystem::path& root, int episodes, int frames,
                                            int size, unsigned seed, bool av1 = false,
                                            const std::string& version = "v3.0");

}  // namespace gp::prompt::testing
