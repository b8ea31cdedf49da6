// `gazeprompt sim`: writes the synthetic GazeMani-style suite as a LeRobot v3.0 dataset.
#include <cstdio>
#include <memory>
#include <string>

#include "cli/command.h"
#include "core/error.h"
#include "sim/episode.h"
#ifdef GP_SIM_HAVE_IO
#include "sim/suite.h"
#endif

namespace {

struct SimCliOptions {
  std::string out;
  std::string tasks = "all";
  int episodes = 8;
  unsigned long long seed = 0;
  int size = 224;
  int fps = 15;
  std::string codec = "av1";
  bool quiet = false;
};

const bool registered = gp::cli::register_command(
    "sim", "Generate the synthetic six-task suite with gaze as a LeRobot v3.0 dataset", [](CLI::App& app) {
      auto o = std::make_shared<SimCliOptions>();
      app.add_option("--out", o->out, "output dataset directory (must not exist)")->required();
      app.add_option("--tasks", o->tasks, "all, or a comma-separated list of t1..t6")->default_val("all");
      app.add_option("--episodes-per-task", o->episodes, "episodes per task")->default_val(8);
      app.add_option("--seed", o->seed, "suite seed")->default_val(0);
      app.add_option("--size", o->size, "head view size in pixels (square)")->default_val(224);
      app.add_option("--fps", o->fps, "frames per second")->default_val(15);
      app.add_option("--codec", o->codec, "av1 or h264")->default_val("av1");
      app.add_flag("--quiet", o->quiet, "no per-episode lines");
      return [o] {
#ifdef GP_SIM_HAVE_IO
        gp::sim::SuiteOptions so;
        so.out = o->out;
        so.tasks = gp::sim::parse_task_list(o->tasks);
        so.episodes_per_task = o->episodes;
        so.seed = o->seed;
        so.sim.head_size = o->size;
        so.sim.fps = o->fps;
        if (o->codec == "av1") so.codec = gp::io::VideoCodec::kAv1;
        else if (o->codec == "h264") so.codec = gp::io::VideoCodec::kH264;
        else throw gp::UserError("--codec: expected av1 or h264, got '" + o->codec + "'");
        const auto summary = gp::sim::write_suite(so, [o](const std::string& line) {
          if (!o->quiet) std::printf("%s\n", line.c_str());
        });
        std::printf("wrote %s: %d episodes, %lld frames in %.1f s (%.0f frames/s)\n", o->out.c_str(), summary.episodes,
                    static_cast<long long>(summary.frames), summary.seconds, summary.frames / summary.seconds);
        return 0;
#else
        throw gp::UserError("this build has no gp_io: cannot write datasets");
#endif
      };
    });

}  // namespace
