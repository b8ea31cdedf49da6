// `gazeprompt export`: the prompted dataset (crosshair at a cue on the head view).
#include <cstdio>
#include <memory>

#include "cli/command.h"
#include "core/shard.h"
#include "prompt/export.h"

namespace {

const bool registered = gp::cli::register_command(
    "export",
    "Write the prompted dataset: the crosshair at a cue (gaze, kalman-future, current, random, none)",
    [](CLI::App& app) {
      auto o = std::make_shared<gp::prompt::ExportOptions>();
      auto in = std::make_shared<std::string>();
      auto out = std::make_shared<std::string>();
      auto shard = std::make_shared<std::string>("0/1");
      auto quiet = std::make_shared<bool>(false);
      app.add_option("--dataset", *in, "input LeRobot dataset (v3.0 or v2.1)")->required();
      app.add_option("--out", *out, "output dataset directory (must not exist)")->required();
      app.add_option("--cue", o->cue, "gaze | kalman-future | current | random | none")
          ->check(CLI::IsMember(gp::prompt::export_cue_names()))
          ->capture_default_str();
      app.add_option("--head-key", o->head_key, "head camera key (default observation.images.cam_high)");
      app.add_option("--format", o->format,
                     "output LeRobot format: v3.0 or v2.1 (openpi's lerobot reads v2.1)")
          ->check(CLI::IsMember({"v3.0", "v2.1"}))
          ->capture_default_str();
      app.add_option("--seed", o->seed, "random cue seed (episode e uses seed + e)")->capture_default_str();
      app.add_option("--horizon", o->horizon_s, "kalman-future horizon, seconds")->capture_default_str();
      app.add_option("--encoder-threads", o->encoder_threads, "encoder threads (0: encoder's choice)")
          ->capture_default_str();
      app.add_option(
             "--aux-targets", o->aux_grid,
             "add observation.gaze_heatmap: GRID x GRID Gaussian of the gaze over the head image's patch "
             "centres (e.g. 16 for pi0's 224/14 SigLIP patches); 0 = none")
          ->capture_default_str();
      app.add_option("--aux-sigma", o->aux_sigma, "--aux-targets Gaussian sigma, in patches")
          ->capture_default_str();
      app.add_flag("--quiet", *quiet, "no progress bar");
      app.add_option("--shard", *shard,
                     "I/N: only the I-th of N contiguous episode ranges (docs/scale-out.md)")
          ->capture_default_str();
      return [o, in, out, quiet, shard] {
        o->shard = gp::Shard::parse(*shard);
        o->in = *in;
        o->out = *out;
        o->progress = !*quiet;
        o->log = [](const std::string& line) { std::fprintf(stderr, "export: %s\n", line.c_str()); };
        const auto s = gp::prompt::export_dataset(*o);
        std::printf("exported %lld episodes, %lld frames of %s with cue '%s' in %.2f s (%.1f frames/s, %s)\n",
                    static_cast<long long>(s.episodes), static_cast<long long>(s.frames), s.head_key.c_str(),
                    o->cue.c_str(), s.seconds, s.frames / std::max(1e-9, s.seconds), s.encoder.c_str());
        std::printf(
            "  crosshair drawn on %lld frames; no crosshair: %lld invalid gaze, %lld no cue, %lld outside\n",
            static_cast<long long>(s.drawn), static_cast<long long>(s.invalid_gaze),
            static_cast<long long>(s.no_cue), static_cast<long long>(s.outside));
        std::printf(
            "  %lld files copied unchanged, %lld head videos re-encoded; cues in meta/gazeprompt_cues.json\n",
            static_cast<long long>(s.files_copied), static_cast<long long>(s.videos_encoded));
        if (s.videos_converted_copied + s.videos_converted_reencoded > 0) {
          std::printf("  written as %s: other cameras' episode videos %lld copied, %lld re-encoded\n",
                      o->format.c_str(), static_cast<long long>(s.videos_converted_copied),
                      static_cast<long long>(s.videos_converted_reencoded));
        }
        return 0;
      };
    });

}  // namespace
