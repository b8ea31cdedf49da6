#pragma once
// CueStream: the one path from a stream of head frames to drawn crosshairs. Export (offline),
// the equivalence checks, the serve processor (online) and the closed-loop rollout's oracle all
// run their frames through it, so the cue drawn at deployment is computed and drawn exactly as
// the one in the training data.
//
// It owns, around one CueSource:
//   episodes     begin_episode(t0) resets the source and makes t0 the episode's start;
//                observe() applies the serving rule instead: a new episode on the first frame,
//                when the instruction changes, and after a gap longer than episode_gap_s;
//   time         the source sees seconds since the episode's start (t - t0);
//   instruction  forwarded to the source (CueSource::set_instruction) before every frame;
//   drawing      draw_crosshair with the stream's style (core/crosshair.h).
// Times are in seconds on the caller's monotonic clock (dataset timestamps offline, arrival times
// online). Points are in the frame's own pixels (core/image.h). Not thread-safe.
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "core/crosshair.h"
#include "core/cue.h"

namespace gp {

struct CueStreamOptions {
  CrosshairStyle style{};
  double episode_gap_s = 5.0;  // observe(): a gap longer than this starts an episode; <= 0: never
};

class CueStream {
 public:
  explicit CueStream(std::unique_ptr<CueSource> source, CueStreamOptions options = {});

  // Starts an episode whose clock starts at t0_seconds.
  void begin_episode(double t0_seconds);
  // The serving rule (see above) for a frame arriving at t_seconds carrying `instruction`
  // (nullopt: the request has none; the last one is kept). True when it started an episode.
  bool observe(double t_seconds, std::optional<std::string_view> instruction);
  void set_instruction(std::string_view instruction);

  // The cue for `frame` at t_seconds (the source sees t_seconds - episode start). Starts an
  // episode at t_seconds when none has begun.
  Cue cue(ConstImageView frame, double t_seconds);
  // Draws cue.point (if any) in place; true when a crosshair was drawn (point inside the image).
  bool draw(ImageView frame, const Cue& cue) const;

  struct Step {
    Cue cue;
    bool drawn = false;
  };
  Step step(ImageView frame, double t_seconds);  // cue(), then draw() on the same frame

  const CueSource& source() const { return *source_; }
  const std::string& instruction() const { return instruction_; }
  double episode_start() const { return episode_start_; }
  const CueStreamOptions& options() const { return options_; }

 private:
  std::unique_ptr<CueSource> source_;
  CueStreamOptions options_;
  bool started_ = false;
  double episode_start_ = 0.0;
  double last_seen_ = 0.0;
  std::string instruction_;
};

}  // namespace gp
