// `gazeprompt cue-check`: offline (exported) vs online (frame-by-frame) cue positions.
#include <cstdio>
#include <memory>

#include "cli/command.h"
#include "prompt/cue_check.h"

namespace {

struct Options {
  std::string dataset, cue, source;
  double tolerance = 0.0;
};

const bool registered = gp::cli::register_command(
    "cue-check", "Re-run the online cue path over an export's frames; report the max difference",
    [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--dataset", o->dataset, "a dataset written by gazeprompt export")->required();
      app.add_option("--cue", o->cue, "expected cue name (default: the export's)");
      app.add_option("--source", o->source, "source dataset (default: the path the export recorded)");
      app.add_option("--tolerance", o->tolerance, "max allowed difference, px")->capture_default_str();
      return [o] {
        const auto r = gp::prompt::cue_check(o->dataset, o->cue, o->source);
        std::printf("cue-check %s: %lld episodes, %lld frames, %lld with a cue on both paths\n", r.cue.c_str(),
                    static_cast<long long>(r.episodes), static_cast<long long>(r.frames),
                    static_cast<long long>(r.with_cue));
        std::printf("  max difference %.9g px, presence mismatches %lld\n", r.max_diff_px,
                    static_cast<long long>(r.presence_mismatch));
        const bool ok = r.max_diff_px <= o->tolerance && r.presence_mismatch == 0;
        std::printf("%s\n", ok ? "OK: offline and online cues agree" : "MISMATCH");
        return ok ? 0 : 2;
      };
    });

}  // namespace
