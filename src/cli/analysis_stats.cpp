// `gazeprompt stats`: success rates with Wilson intervals, changes over a baseline with
// two-sided Fisher p and headroom gain, pooled rows and stage curves from a rollout CSV; or, with
// --closures, where the grasps of a rollout went (analysis/closures.h); or, with --cues, how far
// the drawn cue was from the operator's gaze over the episode and against success (analysis/cues.h).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "analysis/closures.h"
#include "analysis/cues.h"
#include "analysis/rollouts.h"
#include "cli/command.h"
#include "core/error.h"

namespace {

struct StatsOptions {
  std::string rollouts;
  std::string closures;
  std::string cues;
  std::string window;
  gp::analysis::CueOptions cue;
  std::string baseline;
  bool json = false;
};

void parse_window(const std::string& text, gp::analysis::CueOptions& o) {
  const auto colon = text.find(':');
  auto step = [&](const std::string& v, int fallback) {
    if (v.empty()) return fallback;
    std::size_t used = 0;
    int x = -1;
    try {
      x = std::stoi(v, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != v.size() || x < 0)
      throw gp::UserError("--window: '" + text + "' is not FIRST:END with steps >= 0");
    return x;
  };
  if (colon == std::string::npos)
    throw gp::UserError("--window: '" + text + "' is not FIRST:END (e.g. 20:50)");
  o.window_first = step(text.substr(0, colon), 0);
  o.window_end = step(text.substr(colon + 1), -1);
}

int run_cues(const StatsOptions& o) {
  gp::analysis::CueOptions options = o.cue;
  if (!o.window.empty()) parse_window(o.window, options);
  const std::filesystem::path cues = o.cues;
  const std::filesystem::path rollouts =
      o.rollouts.empty() ? cues.parent_path() / "rollouts.csv" : std::filesystem::path(o.rollouts);
  const auto rows = gp::analysis::summarize_cues(cues, rollouts, options);
  if (o.json)
    std::printf("%s\n", gp::analysis::to_json(rows, options).dump(2).c_str());
  else
    std::fputs(gp::analysis::format_cues(rows, options).c_str(), stdout);
  return 0;
}

int run_stats(const StatsOptions& o) {
  if (!o.cues.empty()) {
    if (!o.closures.empty()) throw gp::UserError("give one of --closures and --cues");
    return run_cues(o);
  }
  if (o.rollouts.empty() == o.closures.empty())
    throw gp::UserError("give one of --rollouts, --closures and --cues");
  if (!o.closures.empty()) {
    const auto rows = gp::analysis::summarize_closures(o.closures);
    if (o.json)
      std::printf("%s\n", gp::analysis::to_json(rows).dump(2).c_str());
    else
      std::fputs(gp::analysis::format_closures(rows).c_str(), stdout);
    return 0;
  }
  const auto rollouts = gp::analysis::read_rollouts_csv(o.rollouts);
  const auto tables = gp::analysis::summarize_rollouts(
      rollouts, o.baseline.empty() ? std::nullopt : std::optional<std::string>(o.baseline));
  if (o.json) {
    std::printf("%s\n", gp::analysis::to_json(tables).dump(2).c_str());
  } else {
    std::fputs(gp::analysis::format_tables(tables).c_str(), stdout);
  }
  return 0;
}

const bool registered = gp::cli::register_command(
    "stats", "Rollout statistics: Wilson intervals, Fisher tests, headroom gain, stage curves",
    [](CLI::App& app) {
      auto o = std::make_shared<StatsOptions>();
      app.add_option(
          "--rollouts", o->rollouts,
          "CSV with header method,task,success[,stage] (with --cues: the same rollout's outcomes)");
      app.add_option("--closures", o->closures,
                     "instead: rollout's closures.csv, summarised per method and task (what the grasps took, "
                     "how far the misses were)");
      app.add_option(
          "--cues", o->cues,
          "instead: rollout's cues.csv: the drawn cue's distance from the operator's gaze over the "
          "episode and against success (outcomes from --rollouts, default rollouts.csv beside it)");
      app.add_option(
             "--window", o->window,
             "with --cues: steps FIRST:END whose per-episode error is set against success (END empty: "
             "to the episode's end)")
          ->default_str("0:");
      app.add_option("--bin-steps", o->cue.bin_steps, "with --cues: steps per bin of the error curve")
          ->capture_default_str();
      app.add_option("--max-lag", o->cue.max_lag, "with --cues: lags searched, steps either way")
          ->capture_default_str();
      app.add_option("--head-width", o->cue.head_width,
                     "with --cues: head image width the coordinates are in, px")
          ->capture_default_str();
      app.add_option("--baseline", o->baseline, "method to compare the others against (e.g. vanilla)");
      app.add_flag("--json", o->json, "print JSON instead of tables");
      return [o] { return run_stats(*o); };
    });

}  // namespace
