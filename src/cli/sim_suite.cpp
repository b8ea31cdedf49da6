// `gazeprompt sim`: writes the synthetic GazeMani-style suite as a LeRobot v3.0 dataset and,
// with --raw, the raw VR recording of it (as `gazeprompt make-raw` would).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "cli/command.h"
#include "core/error.h"
#include "sim/episode.h"
#ifdef GP_SIM_HAVE_IO
// gp_prompt exists whenever gp_io does (it needs nothing else), and so whenever GP_SIM_HAVE_IO.
#include "io/lerobot.h"
#include "prompt/calibration.h"
#include "prompt/raw_recording.h"
#include "sim/suite.h"
#endif

namespace {

struct SimCliOptions {
  std::string out;
  std::string tasks = "all";
  int episodes = 8;
  unsigned long long seed = 0;
  bool allow_eval_seeds = false;
  int size = 224;
  int fps = 15;
  std::string codec = "av1";
  std::string format = "v3.0";
  bool quiet = false;
  bool raw = false;
  std::string calibration;
  std::string raw_out;
};

#ifdef GP_SIM_HAVE_IO
// <out>.raw next to the dataset (trailing separators of `out` ignored).
std::filesystem::path default_raw_out(const std::string& out) {
  std::filesystem::path p = std::filesystem::path(out).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  p += ".raw";
  return p;
}
#endif

const bool registered = gp::cli::register_command(
    "sim", "Generate the synthetic six-task suite with gaze as a LeRobot v3.0 dataset", [](CLI::App& app) {
      auto o = std::make_shared<SimCliOptions>();
      app.add_option("--out", o->out, "output dataset directory (must not exist)")->required();
      app.add_option("--tasks", o->tasks, "all, or a comma-separated list of t1..t6")->default_val("all");
      app.add_option("--episodes-per-task", o->episodes, "episodes per task")->default_val(8);
      app.add_option("--seed", o->seed, "suite seed (training suites: below 2^31)")->default_val(0);
      app.add_flag("--allow-eval-seeds", o->allow_eval_seeds,
                   "write a suite from an evaluation seed (>= 2^31)");
      app.add_option("--size", o->size, "head view size in pixels (square)")->default_val(224);
      app.add_option("--fps", o->fps, "frames per second")->default_val(15);
      app.add_option("--codec", o->codec, "av1 or h264")->default_val("av1");
      app.add_option("--format", o->format, "LeRobot format: v3.0 or v2.1 (openpi's lerobot reads v2.1)")
          ->check(CLI::IsMember({"v3.0", "v2.1"}))
          ->default_val("v3.0");
      app.add_flag("--quiet", o->quiet, "no per-episode lines");
      auto* raw = app.add_flag(
          "--raw", o->raw, "also write the raw VR recording (fisheye head video + gaze rays) of the dataset");
      app.add_option("--calibration", o->calibration,
                     "calibration JSON for --raw (default: the simulator calibration for --size)")
          ->needs(raw);
      app.add_option("--raw-out", o->raw_out, "raw recording directory for --raw (default: <out>.raw)")
          ->needs(raw);
      return [o]() -> int {
#ifdef GP_SIM_HAVE_IO
        gp::sim::SuiteOptions so;
        so.out = o->out;
        so.tasks = gp::sim::parse_task_list(o->tasks);
        so.episodes_per_task = o->episodes;
        so.seed = o->seed;
        so.allow_eval_seeds = o->allow_eval_seeds;
        so.sim.head_size = o->size;
        so.sim.fps = o->fps;
        so.codec = gp::io::parse_video_codec(o->codec);
        so.format = o->format;
        // --raw inputs are checked before the suite is generated, so a bad one costs nothing.
        const std::filesystem::path raw_out =
            o->raw_out.empty() ? default_raw_out(o->out) : std::filesystem::path(o->raw_out);
        gp::Calibration calib;
        if (o->raw) {
          if (std::filesystem::exists(raw_out))
            throw gp::UserError("--raw-out: " + raw_out.string() + " already exists");
          calib = o->calibration.empty() ? gp::prompt::sim_calibration(o->size)
                                         : gp::prompt::load_calibration(o->calibration);
          if (calib.view_width != o->size || calib.view_height != o->size)
            throw gp::UserError("--calibration " + o->calibration + ": view is " +
                                std::to_string(calib.view_width) + "x" + std::to_string(calib.view_height) +
                                ", but --size is " + std::to_string(o->size));
        }
        const auto summary = gp::sim::write_suite(so, [o](const std::string& line) {
          if (!o->quiet) std::printf("%s\n", line.c_str());
        });
        std::printf("wrote %s: %d episodes, %lld frames in %.1f s (%.0f frames/s)\n", o->out.c_str(),
                    summary.episodes, static_cast<long long>(summary.frames), summary.seconds,
                    summary.frames / summary.seconds);
        if (o->raw) {
          gp::prompt::RawWriteOptions w;
          w.progress = !o->quiet;
          const auto ds = gp::io::LeRobotDataset::open(o->out);
          const auto s = gp::prompt::write_raw_recording(ds, calib, raw_out, w);
          std::printf("wrote %s: %lld episodes, %lld frames, %lld without a gaze ray; rays from %s\n",
                      raw_out.string().c_str(), static_cast<long long>(s.episodes),
                      static_cast<long long>(s.frames), static_cast<long long>(s.invalid_gaze),
                      s.gaze_source.c_str());
        }
        return 0;
#else
        throw gp::UserError("this build has no gp_io: cannot write datasets");
#endif
      };
    });

}  // namespace
