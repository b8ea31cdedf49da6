#pragma once
// Offline/online cue equivalence through the real serving path (paper `app:cue_baselines`: "the
// same implementation is used to precompute training cues and to generate cues online").
//
// serve_cue_check() replays every episode of an exported dataset's SOURCE through a real
// `gazeprompt serve` proxy (serve/proxy.h: the websocket proxy, its RequestProcessor, the
// msgpack-numpy wire encoding and, by default, the background cue worker runtime::AsyncCue)
// in front of a recording upstream (an openpi-protocol policy server in this process that keeps
// every request it receives and answers a zero action chunk). The robot side is a websocket
// client that sends each decoded source head frame as the ALOHA observation
// {"images": {"cam_high": uint8 [3, H, W]}, "state": f4 [14], "prompt": <episode task>},
// paced at the dataset's fps (so the cue's clock, the request arrival times, advances as the
// dataset's timestamps do). Each episode gets its own proxy, whose cue factory is seeded with
// the export's seed + episode_index (what export seeds its per-episode source with).
//
// Lag semantics checked: with the background worker (serve --background) the cue drawn on the
// frame of request k is the one computed from frame k-1 (AsyncCue returns the newest cue
// finished before the call), and request 0 of an episode carries none; without it (lag 0) the
// cue of frame k itself. So the online point of request k is compared with the offline point of
// frame k - lag, for k = lag .. n-1; they must be equal (position cues: exactly; the gaze cue:
// within 1e-3 px, float rounding). An online point that instead equals an older offline point
// (the worker was still busy: a frame was dropped) counts as `stale`, not as a match.
//
// Offline references: for kalman-future, current, random and none the export's own sidecar
// points (meta/gazeprompt_cues.json); for --cue gaze with a predictor run, the same run stepped
// in this process synchronously over the same decoded frames with the episode's instruction
// (the export's sidecar holds the recorded gaze, which a predictor does not reproduce).
//
// Pixel checks, per compared request with a point: the image the upstream received must equal
// the source frame with the crosshair drawn (core/crosshair.h) at the reported point; it
// differs from the
// source frame only inside the crosshair's box at the reported point (max |difference|
// elsewhere is reported, must be 0), and where the crosshair is found in it (the centroid of
// the pixels that became more cyan than in the source frame by more than `pixel_threshold`)
// is compared with where
// it is found in the EXPORTED frame k - lag (decoded from the export's video, against the
// decoded source frame; position cues): the online crosshair and the exported one must lie at
// the same place. Presence must agree too (both drew or neither did).
//
// Errors: gp::UserError naming the file or value; a peer failure names the stage.

#include <cstdint>
#include <filesystem>
#include <string>

namespace gp::prompt {

struct ServeCueCheckOptions {
  std::string cue;               // "" accepts the export's; otherwise must match it
  std::filesystem::path source;  // "" uses the path the export recorded
  std::string predictor_run;     // --cue gaze: the run served (required for gaze)
  std::string device = "cpu";    // predictor device
  bool background = true;        // the background cue worker (lag 1); false: lag 0
  double fps = 0.0;              // request pacing; 0: the dataset's fps
  std::int64_t max_frames = 0;   // per episode; 0: all
  int pixel_threshold = 100;     // cyan gain (min(G, B) - R) counted as crosshair
  double upstream_timeout_s = 30.0;
};

struct ServeCueCheckResult {
  std::string cue;
  int lag = 1;
  std::int64_t episodes = 0;
  std::int64_t requests = 0;           // frames sent through the proxy
  std::int64_t compared = 0;           // requests k >= lag compared with offline frame k - lag
  std::int64_t online_cues = 0;        // compared requests whose reply carried a point
  std::int64_t offline_cues = 0;       // compared offline frames with a point
  std::int64_t presence_mismatch = 0;  // one side has a point, the other none
  std::int64_t stale = 0;              // online point equal to an older offline point
  std::int64_t point_mismatch = 0;     // online point matching no recent offline point
  double max_point_diff_px = 0.0;      // max |online - offline(k - lag)|, where both have one
  double mean_point_diff_px = 0.0;
  // kalman-future only: the cue's clock online is the request arrival time, the export's the
  // dataset timestamps, so pacing jitter (amplified by the horizon) separates them; this is the
  // max difference from the same cue re-run offline on the client's send times instead, which
  // leaves only the send-to-arrival latency.
  double max_point_diff_client_clock_px = 0.0;
  std::int64_t crosshairs_located = 0;  // frames where both images showed a crosshair
  double max_crosshair_shift_px = 0.0;  // online vs exported crosshair centroid (position cues)
  // Compared requests with a point, and over them the max |difference| between the image the
  // upstream received and the source frame with the crosshair drawn at the reported point
  // (core/crosshair.h): 0 when serve drew exactly that crosshair there.
  std::int64_t rendered_compared = 0;
  int max_render_diff = 0;
  int max_outside_diff = 0;             // max |online - source| outside the crosshair box
  std::int64_t first_request_cues = 0;  // request 0 of an episode carrying a point (lag 1: must be 0)
};

ServeCueCheckResult serve_cue_check(const std::filesystem::path& exported,
                                    const ServeCueCheckOptions& options = {});

}  // namespace gp::prompt
