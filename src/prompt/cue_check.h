#pragma once
// Offline/online cue equivalence (paper `app:cue_baselines`: "the same implementation is used
// to precompute training cues and to generate cues online"; the paper measured 0.706 px).
//
// cue_check() re-runs the ONLINE path over an exported dataset's source episodes: a fresh
// core CueStream per episode around export_cue_source (prompt/export.h: seeded as export seeds
// it; for --cue gaze the source's observation.gaze / gaze_valid) fed the decoded head frames one
// at a time with their timestamps, exactly as serving feeds it, and compares every point with
// the export's sidecar (meta/gazeprompt_cues.json). Points are stored as JSON doubles that
// round-trip exactly, so for the same decoded frames the difference must be 0.
//
// Errors: gp::UserError naming the file or value.

#include <cstdint>
#include <filesystem>
#include <string>

namespace gp::prompt {

struct CueCheckResult {
  std::string cue;
  std::int64_t episodes = 0;
  std::int64_t frames = 0;
  std::int64_t with_cue = 0;           // frames where both paths gave a point
  std::int64_t presence_mismatch = 0;  // one path gave a point, the other none
  double max_diff_px = 0.0;            // max Euclidean distance, head-image pixels
};

// `cue`: "" accepts the sidecar's cue, otherwise it must match it. `source`: "" uses the
// sidecar's recorded source dataset path.
CueCheckResult cue_check(const std::filesystem::path& exported, const std::string& cue = "",
                         const std::filesystem::path& source = {});

}  // namespace gp::prompt
