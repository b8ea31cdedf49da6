#include "prompt/cue_check.h"

#include <cmath>
#include <optional>

#include "core/cue.h"
#include "core/cue_stream.h"
#include "core/error.h"
#include "io/lerobot.h"
#include "prompt/export.h"

namespace gp::prompt {

CueCheckResult cue_check(const std::filesystem::path& exported, const std::string& cue,
                         const std::filesystem::path& source) {
  const CueSidecar side = read_cue_sidecar(exported);
  if (!cue.empty() && cue != side.cue)
    throw UserError(exported.string() + ": exported with --cue " + side.cue + ", not " + cue);
  const io::LeRobotDataset ds = io::LeRobotDataset::open(source.empty() ? side.source : source);
  CueCheckResult r;
  r.cue = side.cue;
  for (std::size_t k = 0; k < side.episode_index.size(); ++k) {
    const std::int64_t ep = side.episode_index[k];
    const auto& want = side.points[k];
    if (static_cast<std::int64_t>(want.size()) != ds.episode(ep).length)
      throw UserError(exported.string() + ": sidecar has " + std::to_string(want.size()) +
                      " points for episode " + std::to_string(ep) + ", the source has " +
                      std::to_string(ds.episode(ep).length) + " frames");
    std::vector<std::optional<Vec2>> got(want.size());
    CueStream online(export_cue_source(ds, ep, side.cue, side.seed, side.horizon_s));
    online.begin_episode(0.0);
    const io::Column ts = ds.read_column(ep, "timestamp");
    auto reader = ds.open_video(ep, side.head_key);
    ImageRGB8 frame;
    std::size_t decoded = 0;
    while (decoded < got.size() && reader->next(frame)) {
      got[decoded] = online.cue(frame.view(), ts.at(static_cast<std::int64_t>(decoded))).point;
      ++decoded;
    }
    if (decoded != got.size())
      throw UserError(ds.root().string() + ": episode " + std::to_string(ep) + " decoded short");
    for (std::size_t i = 0; i < got.size(); ++i) {
      ++r.frames;
      if (got[i].has_value() != want[i].has_value()) {
        ++r.presence_mismatch;
      } else if (got[i]) {
        ++r.with_cue;
        r.max_diff_px = std::max(r.max_diff_px, std::hypot(got[i]->x - want[i]->x, got[i]->y - want[i]->y));
      }
    }
    ++r.episodes;
  }
  return r;
}

}  // namespace gp::prompt
