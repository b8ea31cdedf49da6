// `gazeprompt register`: raw teleoperation recording -> LeRobot dataset with observation.gaze.
#include <cstdio>
#include <memory>

#include "cli/command.h"
#include "core/shard.h"
#include "core/smoother.h"
#include "prompt/register.h"

namespace {

struct Options {
  std::string recording, calibration, out, filter = "kalman";
  gp::KalmanConfig kalman = gp::prompt::gaze_kalman_defaults();
  std::string codec = "av1";
  std::string format = "v3.0";
  std::string shard = "0/1";
  bool quiet = false;
};

const bool registered = gp::cli::register_command(
    "register", "Register a raw VR recording's gaze rays to the head view; write a LeRobot dataset",
    [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--recording", o->recording, "raw recording directory (docs/registration.md)")
          ->required();
      app.add_option("--calibration", o->calibration, "calibration JSON (default: the recording's own)");
      app.add_option("--out", o->out, "dataset directory to create")->required();
      app.add_option("--filter", o->filter,
                     "gaze trace filter: kalman (causal), rts (offline smoother), none")
          ->capture_default_str();
      app.add_option("--kalman-r", o->kalman.r_x, "measurement variance, px^2 of the 2160-px crop")
          ->capture_default_str()
          ->each([o](const std::string&) { o->kalman.r_y = o->kalman.r_x; });
      app.add_option("--kalman-sigma-a", o->kalman.sigma_a, "white-acceleration std, px/s^2")
          ->capture_default_str();
      app.add_option("--kalman-gate", o->kalman.gate_px, "innovation gate, px")->capture_default_str();
      app.add_option("--kalman-max-coast", o->kalman.max_coast, "frames coasted before the track drops")
          ->capture_default_str();
      app.add_option("--codec", o->codec, "video codec of the dataset: av1 (LeRobot's default) or h264")
          ->capture_default_str();
      app.add_option("--format", o->format, "LeRobot format: v3.0 or v2.1 (openpi's lerobot reads v2.1)")
          ->check(CLI::IsMember({"v3.0", "v2.1"}))
          ->capture_default_str();
      app.add_option("--shard", o->shard,
                     "I/N: only the I-th of N contiguous episode ranges (docs/scale-out.md)")
          ->capture_default_str();
      app.add_flag("--quiet", o->quiet, "no progress line");
      return [o] {
        gp::prompt::RegisterOptions r;
        r.recording = o->recording;
        r.calibration = o->calibration;
        r.out = o->out;
        r.filter = gp::parse_trace_filter(o->filter);
        r.kalman = o->kalman;
        r.video.codec = gp::io::parse_video_codec(o->codec);
        r.format = o->format;
        r.progress = !o->quiet;
        r.shard = gp::Shard::parse(o->shard);
        const auto s = gp::prompt::register_recording(r);
        std::printf("registered %lld episodes, %lld frames: %lld with gaze (%.1f%%), filter %s\n",
                    static_cast<long long>(s.episodes), static_cast<long long>(s.frames),
                    static_cast<long long>(s.registered), s.frames ? 100.0 * s.registered / s.frames : 0.0,
                    o->filter.c_str());
        for (const auto& [k, v] : s.failures)
          std::printf("  gap frames (%s): %lld\n", k.c_str(), static_cast<long long>(v));
        std::printf("  filter: %lld gated measurements, %lld track losses\n",
                    static_cast<long long>(s.rejected), static_cast<long long>(s.lost));
        std::printf("wrote %s\n", o->out.c_str());
        return 0;
      };
    });

}  // namespace
