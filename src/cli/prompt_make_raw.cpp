// `gazeprompt make-raw`: a simulated LeRobot dataset -> the raw VR recording of its episodes.
#include <cstdio>
#include <memory>

#include "cli/command.h"
#include "core/error.h"
#include "io/lerobot.h"
#include "prompt/calibration.h"
#include "prompt/raw_recording.h"

namespace {

struct Options {
  std::string dataset, calibration, out, head_key;
  bool quiet = false;
};

const bool registered = gp::cli::register_command(
    "make-raw", "Write the raw VR recording (fisheye head video + gaze rays) of a simulated dataset",
    [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--dataset", o->dataset, "simulated LeRobot dataset (gazeprompt sim)")->required();
      app.add_option("--calibration", o->calibration,
                     "calibration JSON (default: the simulator calibration for the head view size)");
      app.add_option("--out", o->out, "raw recording directory to create")->required();
      app.add_option("--head-key", o->head_key, "head camera key (default observation.images.cam_high)");
      app.add_flag("--quiet", o->quiet, "no progress line");
      return [o] {
        const auto ds = gp::io::LeRobotDataset::open(o->dataset);
        gp::Calibration calib;
        if (!o->calibration.empty()) {
          calib = gp::prompt::load_calibration(o->calibration);
        } else {
          const std::string key = o->head_key.empty() ? "observation.images.cam_high" : o->head_key;
          int size = 0;
          for (const auto& c : ds.cameras())
            if (c.key == key) size = c.width;
          if (size == 0 && o->head_key.empty() && !ds.cameras().empty()) size = ds.cameras().front().width;
          if (size == 0) throw gp::UserError(o->dataset + ": no camera '" + key + "'");
          calib = gp::prompt::sim_calibration(size);
        }
        gp::prompt::RawWriteOptions w;
        w.head_key = o->head_key;
        w.progress = !o->quiet;
        const auto s = gp::prompt::write_raw_recording(ds, calib, o->out, w);
        std::printf("wrote %s: %lld episodes, %lld frames, %lld without a gaze ray; rays from %s\n",
                    o->out.c_str(), static_cast<long long>(s.episodes), static_cast<long long>(s.frames),
                    static_cast<long long>(s.invalid_gaze), s.gaze_source.c_str());
        return 0;
      };
    });

}  // namespace
