#pragma once
// `gazeprompt rollout`: the closed-loop evaluation client (docs/closed-loop.md). It drives the
// world (sim/world.h) as an openpi client: per request it sends
//   {"images": {"cam_high", "cam_left_wrist", "cam_right_wrist"}: uint8 [3, H, W] (CHW, as openpi's
//    ALOHA examples and AlohaInputs; HWC with image_layout = kHwc), "state": float32 [14],
//    "prompt": str, "sim_oracle": {"task", "seed", "step", "fps"}}
// executes the first `replan` rows of the returned "actions" [H, 14] (float32 or float64), and
// asks again. Each episode uses its own connection, so a proxy in between (gazeprompt serve)
// starts its per-client state afresh per episode, as when a robot process reconnects.
//
// Seeds: episode e of task T uses sim::episode_seed(seed, T, e); `seed` must be an evaluation
// seed (>= sim::kFirstEvalSeed) unless allow_training_seeds.
//
// Output (out/): rollouts.csv, one row per episode, appended and flushed as each ends:
//   method,task,episode,seed,instruction,success,progress,stage,steps,seconds,error
// (analysis/rollouts.h reads it as it is). An episode the server could not serve (unreachable,
// timeout, text error frame, wrong action shape, a non-finite action) is a row with `error` set
// and empty success; on_error = kStop ends the run after it. A rerun with the same out/ skips
// the episodes that already have a row without an error. With record_dir the episodes are also
// written as a LeRobot dataset in record_format (v3.0 or v2.1): the policy's own observations
// and the executed actions. With video, out/videos/<task>_<episode>.mp4 holds each episode's head view.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/shard.h"
#include "io/video.h"
#include "sim/episode.h"
#include "sim/world.h"

namespace gp::closedloop {

enum class OnError { kContinue, kStop };
enum class ImageLayout { kChw, kHwc };

struct RolloutOptions {
  std::string server;  // ws://HOST:PORT[/PATH]
  std::vector<sim::TaskId> tasks = sim::all_tasks();
  int episodes = 10;  // per task
  std::uint64_t seed = sim::kFirstEvalSeed;
  bool allow_training_seeds = false;
  std::filesystem::path out;
  std::string method = "policy";
  std::string instruction;  // empty: each seed's own
  int replan = 5;
  // Temporal ensembling (ACT, Zhao et al. 2023): every chunk taken is kept while it covers the
  // current step, and the executed action is the mean of all kept chunks' rows for that step,
  // weighted exp(-m * i) with i = 0 for the oldest chunk (ACT's w_i). Unset: the newest chunk's
  // row alone (plain chunking). With replan = 1 this is ACT's scheme; with replan = r each step
  // averages the ceil(H / r) chunks that overlap it. m >= 0.
  std::optional<double> ensemble;
  ImageLayout layout = ImageLayout::kChw;
  OnError on_error = OnError::kContinue;
  double timeout_s = 30.0;
  std::filesystem::path record_dir;    // empty: no dataset
  std::string record_format = "v3.0";  // LeRobot codebase_version of record_dir: v3.0 or v2.1
  bool video = false;
  io::VideoCodec codec = io::VideoCodec::kH264;
  sim::SimOptions sim;
  sim::Perturbations perturb;
  // Oracle gaze (the benchmark's upper bound for the predictor): the head image of every request
  // carries the crosshair (core/crosshair.h, as export draws it) at the simulated operator's own
  // filtered gaze for the episode's seed at the current step: sim::generate_episode's gaze trace
  // (the operator's plan for that seed, indexed by time; held at its last sample after the plan
  // ends; no crosshair on frames where the tracker had no sample). Not with `instruction`.
  bool oracle_gaze = false;
  // Cue log (closed-loop cue quality): out/cues.csv, one row per request,
  //   method,task,episode,step,cue_x,cue_y,operator_x,operator_y,operator_valid
  // cue_x/y: the "gazeprompt" key's "gaze" of the reply (serve/processor.h; empty when the proxy
  // drew nothing or is absent), head pixels; operator_*: the simulated operator's filtered gaze
  // at that step (as for oracle_gaze). Rows are appended when the episode ends.
  bool cue_log = false;
  // Every rollout also writes out/closures.csv, one row per gripper closure (sim::Closure):
  //   method,task,episode,arm,step,took,nearest,dxy_m,dz_m
  // took: the object taken ("" on nothing); nearest, dxy_m, dz_m: the candidate nearest the
  // fingertips and the offset to its grasp point (metres; dz above it positive). Appended when
  // the episode ends, as cues.csv.

  // Stream every frame: send an observation at every step (as a robot streaming its camera),
  // but take a new chunk only every `replan` steps; the replies in between are discarded. The
  // executed actions are those of the non-streaming client; what changes is that a proxy in
  // between (gazeprompt serve) sees every frame, so the gaze predictor's 3-frame window holds
  // consecutive frames, as in training (docs/benchmark.md: without it the window spans 3 requests).
  bool stream = false;
  // Only this shard (core/shard.h) of the run's (task, episode) pairs, in run order (tasks in
  // the given order, episodes 0..episodes-1 within each): a contiguous range. Seeds stay those
  // of the unsharded run (sim::episode_seed of the pair), so N shards run exactly the
  // episodes of one run; `gazeprompt merge` joins their rollouts.csv files.
  Shard shard{};
};

struct EpisodeResult {
  sim::TaskId task = sim::TaskId::kT1;
  int episode = 0;
  std::uint64_t seed = 0;
  std::string instruction;
  bool success = false;
  double progress = 0.0;
  int stage = 0;
  int steps = 0;
  double seconds = 0.0;
  int requests = 0;
  double request_ms = 0.0;  // summed round-trip time of the requests
  std::string error;        // non-empty: the episode could not be run
};

struct RolloutSummary {
  int run = 0, skipped = 0, errors = 0, successes = 0;
  std::vector<EpisodeResult> episodes;  // those run now
};

// Throws gp::UserError for bad options; an episode's server problems are rows, not exceptions
// (unless on_error = kStop, which throws after writing the row).
RolloutSummary run_rollouts(const RolloutOptions& options,
                            const std::function<void(const std::string&)>& log = nullptr);

// The chunks of one episode and their weighting under RolloutOptions::ensemble; steps are world
// steps (0-based). Not thread-safe.
class ChunkEnsemble {
 public:
  explicit ChunkEnsemble(double m);
  // The chunk a request at world step `step` returned: row k is its action for step + k.
  // Chunks must be added in increasing step order.
  void add(int step, std::vector<sim::State14> chunk);
  // The weighted mean of the kept chunks' rows for `step`; drops the chunks that end before it.
  // Throws std::logic_error when no chunk covers `step`.
  sim::State14 action(int step);
  std::size_t kept() const { return chunks_.size(); }

 private:
  double m_;
  int last_step_ = -1;
  std::vector<std::pair<int, std::vector<sim::State14>>> chunks_;
};

// "chw" | "hwc"; "continue" | "stop".
ImageLayout parse_image_layout(const std::string& name);
OnError parse_on_error(const std::string& name);

// The request frame for one observation (exposed for tests and the benchmark).
std::string pack_observation(const sim::Observation& obs, ImageLayout layout, sim::TaskId task,
                             std::uint64_t seed, int step, int fps, std::vector<std::uint8_t>& scratch);

}  // namespace gp::closedloop
