#pragma once
// Cue sources: where (if anywhere) to draw the crosshair on each head frame of an episode.
// One interface for every variant the paper compares (`sec:result:ablation`): predicted gaze
// (gp::runtime, needs the predictor), Kalman future position, current position (colour blob),
// seeded random, and none. The same object computes cues offline (dataset export) and online
// (serving), so both paths produce identical points for identical frames.
//
// Points are in the pixel coordinates of the frame passed in (core/image.h convention).
// A CueSource is stateful (one episode at a time) and not thread-safe.

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/image.h"

namespace gp {

struct Cue {
  std::optional<Vec2> point;         // nullopt: draw nothing for this frame
  std::optional<double> confidence;  // [0, 1], the gaze cue's (runtime/streaming_predictor.h); nullopt if n/a
};

class CueSource {
 public:
  virtual ~CueSource() = default;
  // The cue for `frame`, observed at time `t_seconds` (monotonic within an episode; the
  // difference to the previous call is the actual inter-frame interval).
  virtual Cue next(ConstImageView frame, double t_seconds) = 0;
  // Starts a new episode: clears filters, caches and EMA state. The random cue draws a new
  // sequence for each new episode (see CueOptions::seed).
  virtual void reset() = 0;
  virtual std::string name() const = 0;  // "gaze", "kalman-future", "current", "random", "none"
  // False only for a source whose next() never returns a point ("none"): a consumer may then
  // treat the frames as final before the cue is asked for (the proxy forwards them as they
  // arrive).
  virtual bool may_draw() const { return true; }
  // The task instruction for the following next() calls. Sources that condition on it (the
  // runtime's gaze cue) re-encode only when the text differs; the others ignore it.
  virtual void set_instruction(std::string_view /*instruction*/) {}
};

struct CueOptions {
  // Random cue: a new source's first episode draws from std::mt19937_64(seed), so a source
  // built per episode with its own seed (export: seed + episode_index) is reproducible; each
  // reset() after at least one next() starts the next episode e = 1, 2, ... of the same source
  // with a seed derived from (seed, e), so episodes served on one connection differ. A reset()
  // with no next() since the previous one (or since construction) keeps the current episode.
  unsigned long long seed = 0;
  // Kalman future-position horizon (paper: 0.541 s); colour range for the blob detector
  // is BlobConfig's default unless the caller builds the source itself.
  double horizon_s = 0.541;
};

// Builds "kalman-future", "current", "random" or "none"; throws gp::UserError for other names
// ("gaze" is built by gp::runtime, which owns the predictor).
std::unique_ptr<CueSource> make_position_cue(const std::string& name, const CueOptions& options = {});

// The recorded gaze of one episode as a source (name "gaze"; nullopt points draw nothing, e.g.
// gaze_valid false), whatever the frame. fps == 0: the k-th next() since the last reset() returns
// points[k] (export: one call per recorded frame); UserError past the end. fps > 0: next(frame, t)
// returns the sample nearest t, points[round(t * fps)] clamped to the recording (a client that
// asks only on some steps, as the closed-loop oracle does).
std::unique_ptr<CueSource> make_recorded_cue(std::vector<std::optional<Vec2>> points, double fps = 0.0);

}  // namespace gp
