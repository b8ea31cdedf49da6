// `gazeprompt rollout`: closed-loop episodes of the world against an openpi policy server
// (closedloop/rollout.h, docs/closed-loop.md).
#include <cstdio>
#include <memory>
#include <string>

#include "cli/command.h"
#include "closedloop/rollout.h"
#include "core/error.h"
#include "core/shard.h"
#include "sim/suite.h"

namespace {

struct Options {
  gp::closedloop::RolloutOptions r;
  std::string out, record;
  std::string tasks = "all";
  std::string layout = "chw";
  std::string on_error = "continue";
  std::string perturb = "none";
  std::string codec = "h264";
  unsigned long long seed = gp::sim::kFirstEvalSeed;
  std::string shard = "0/1";
  bool quiet = false;
};

int run(Options& o) {
  gp::closedloop::RolloutOptions& r = o.r;
  r.out = o.out;
  r.record_dir = o.record;
  r.tasks = gp::sim::parse_task_list(o.tasks);
  r.layout = gp::closedloop::parse_image_layout(o.layout);
  r.on_error = gp::closedloop::parse_on_error(o.on_error);
  r.perturb = gp::sim::parse_perturbations(o.perturb);
  r.codec = gp::io::parse_video_codec(o.codec);
  r.seed = o.seed;
  r.shard = gp::Shard::parse(o.shard);
  const auto s = gp::closedloop::run_rollouts(r, [&](const std::string& line) {
    if (!o.quiet) std::printf("%s\n", line.c_str());
    std::fflush(stdout);
  });
  std::printf("rollout: %d episodes run (%d successes, %d errors), %d already in %s/rollouts.csv\n", s.run,
              s.successes, s.errors, s.skipped, o.out.c_str());
  return s.errors > 0 ? 3 : 0;
}

const bool registered = gp::cli::register_command(
    "rollout", "Closed-loop episodes of the six-task world against an openpi policy server",
    [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      gp::closedloop::RolloutOptions& r = o->r;
      app.add_option("--server", r.server, "policy server (or gazeprompt serve), ws://HOST:PORT")->required();
      app.add_option("--out", o->out, "output folder: rollouts.csv (appended; a rerun resumes)")->required();
      app.add_option("--tasks", o->tasks, "all, or a comma-separated list of t1..t6")->capture_default_str();
      app.add_option("--episodes", r.episodes, "episodes per task")->capture_default_str();
      app.add_option("--seed", o->seed, "evaluation suite seed (>= 2^31)")->capture_default_str();
      app.add_flag("--allow-training-seeds", r.allow_training_seeds, "evaluate on a seed below 2^31 anyway");
      app.add_option("--method", r.method, "the 'method' column of rollouts.csv")->capture_default_str();
      app.add_option("--instruction", r.instruction,
                     "instruction for every episode (default: each seed's own)");
      app.add_option("--replan", r.replan, "actions executed from each chunk before asking again")
          ->capture_default_str();
      app.add_option_function<double>(
          "--ensemble", [o](double m) { o->r.ensemble = m; },
          "temporal ensembling (ACT): each step's action is the exp(-M*i)-weighted mean of every chunk "
          "covering it, i = 0 the oldest (ACT: M = 0.01, --replan 1); unset: the newest chunk alone");
      app.add_option("--image-layout", o->layout, "chw (openpi ALOHA) or hwc")->capture_default_str();
      app.add_option("--on-error", o->on_error, "continue | stop after an episode the server failed")
          ->capture_default_str();
      app.add_option("--timeout", r.timeout_s, "seconds to wait for the server per step")
          ->capture_default_str();
      app.add_option("--record", o->record, "also write the episodes as a LeRobot dataset here");
      app.add_option("--format", r.record_format, "LeRobot version of --record: v3.0 or v2.1")
          ->capture_default_str();
      app.add_flag("--video", r.video, "one head-view MP4 per episode under OUT/videos");
      app.add_flag("--stream", r.stream,
                   "send every frame (a proxy sees them all); take a new chunk every --replan steps");
      app.add_flag("--cue-log", r.cue_log,
                   "OUT/cues.csv: the proxy's cue per request beside the operator's own gaze");
      app.add_flag("--oracle-gaze", r.oracle_gaze,
                   "draw the simulated operator's own gaze (the seed's plan, by time) on the head view of "
                   "every request");
      app.add_option("--codec", o->codec, "video codec of --record and --video: h264 or av1")
          ->capture_default_str();
      app.add_option("--fps", r.sim.fps, "world frames per second")->capture_default_str();
      app.add_option("--size", r.sim.head_size, "head view size in pixels")->capture_default_str();
      app.add_option("--perturb", o->perturb, "none, or distractors[=N],table (paper app:robustness)")
          ->capture_default_str();
      app.add_option(
             "--shard", o->shard,
             "I/N: only the I-th of N contiguous ranges of the run's (task, episode) pairs, same seeds "
             "(docs/scale-out.md)")
          ->capture_default_str();
      app.add_flag("--quiet", o->quiet, "no per-episode lines");
      return [o] { return run(*o); };
    });

}  // namespace
