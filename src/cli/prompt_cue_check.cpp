// `gazeprompt cue-check`: offline (exported) vs online (served) cue positions. By default every
// source episode is replayed through a real serve proxy (prompt/cue_check_serve.h);
// --in-process only re-runs the cue code over the decoded frames (prompt/cue_check.h).
#include <cstdio>
#include <memory>

#include "cli/command.h"
#include "core/error.h"
#include "prompt/cue_check.h"
#ifdef GP_HAVE_CUE_CHECK_SERVE
#include "prompt/cue_check_serve.h"
#endif

namespace {

struct Options {
  std::string dataset, cue, source, predictor, device = "cpu";
  double tolerance = 0.0;
  double crosshair_tolerance = 3.0;
  bool in_process = false;
  bool no_background = false;
  double fps = 0.0;
  long long max_frames = 0;
};

int run_in_process(const Options& o) {
  const auto r = gp::prompt::cue_check(o.dataset, o.cue, o.source);
  std::printf("cue-check --in-process %s: %lld episodes, %lld frames, %lld with a cue on both paths\n",
              r.cue.c_str(), static_cast<long long>(r.episodes), static_cast<long long>(r.frames),
              static_cast<long long>(r.with_cue));
  std::printf("  max difference %.9g px, presence mismatches %lld\n", r.max_diff_px,
              static_cast<long long>(r.presence_mismatch));
  const bool ok = r.max_diff_px <= o.tolerance && r.presence_mismatch == 0;
  std::printf("%s\n", ok ? "OK: offline and online cues agree" : "MISMATCH");
  return ok ? 0 : 2;
}

int run_served(const Options& o) {
#ifdef GP_HAVE_CUE_CHECK_SERVE
  gp::prompt::ServeCueCheckOptions so;
  so.cue = o.cue;
  so.source = o.source;
  so.predictor_run = o.predictor;
  so.device = o.device;
  so.background = !o.no_background;
  so.fps = o.fps;
  so.max_frames = o.max_frames;
  const auto r = gp::prompt::serve_cue_check(o.dataset, so);
  std::printf(
      "cue-check %s through serve (%s, lag %d: request k carries the cue of frame k-%d): %lld episodes, "
      "%lld requests, %lld compared\n",
      r.cue.c_str(), so.background ? "background worker" : "inline", r.lag, r.lag,
      static_cast<long long>(r.episodes), static_cast<long long>(r.requests),
      static_cast<long long>(r.compared));
  std::printf(
      "  cues: online %lld, offline %lld; presence mismatches %lld; stale %lld; point mismatches %lld\n",
      static_cast<long long>(r.online_cues), static_cast<long long>(r.offline_cues),
      static_cast<long long>(r.presence_mismatch), static_cast<long long>(r.stale),
      static_cast<long long>(r.point_mismatch));
  std::printf(
      "  point difference max %.9g px, mean %.9g px; crosshairs located %lld, max shift from the export's "
      "%.3f px; max change outside the crosshair %d; exact renders %lld, max difference %d; first requests "
      "with a cue %lld\n",
      r.max_point_diff_px, r.mean_point_diff_px, static_cast<long long>(r.crosshairs_located),
      r.max_crosshair_shift_px, r.max_outside_diff, static_cast<long long>(r.rendered_compared),
      r.max_render_diff, static_cast<long long>(r.first_request_cues));
  const bool ok = r.max_point_diff_px <= o.tolerance && r.presence_mismatch == 0 && r.stale == 0 &&
                  r.max_render_diff == 0 && r.max_crosshair_shift_px <= o.crosshair_tolerance &&
                  r.max_outside_diff == 0 && r.first_request_cues == 0 &&
                  (o.tolerance > 0.0 || r.point_mismatch == 0);
  std::printf("%s\n", ok ? "OK: the served cues are the exported ones" : "MISMATCH");
  return ok ? 0 : 2;
#else
  (void)o;
  throw gp::UserError("this build has no serve proxy (gp_serve); use --in-process");
#endif
}

const bool registered = gp::cli::register_command(
    "cue-check", "Replay an export's episodes through a real serve proxy; compare served and exported cues",
    [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--dataset", o->dataset, "a dataset written by gazeprompt export")->required();
      app.add_option("--cue", o->cue, "expected cue name (default: the export's)");
      app.add_option("--source", o->source, "source dataset (default: the path the export recorded)");
      app.add_option("--predictor", o->predictor,
                     "predictor run served for a --cue gaze export (required there)");
      app.add_option("--device", o->device, "predictor device: cpu | cuda")->capture_default_str();
      app.add_option("--tolerance", o->tolerance, "max allowed point difference, px")->capture_default_str();
      app.add_option("--crosshair-tolerance", o->crosshair_tolerance,
                     "max distance between the online and the exported crosshair found in the images, px")
          ->capture_default_str();
      app.add_option("--fps", o->fps, "request pacing (default: the dataset's fps)");
      app.add_option("--max-frames", o->max_frames, "frames per episode (0: all)")->capture_default_str();
      app.add_flag("--no-background", o->no_background, "serve without the background worker (lag 0)");
      app.add_flag("--in-process", o->in_process,
                   "only re-run the cue code over the decoded frames (agrees by construction; no serving)");
      return [o] { return o->in_process ? run_in_process(*o) : run_served(*o); };
    });

}  // namespace
