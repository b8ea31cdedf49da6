// `gazeprompt stats`: success rates with Wilson intervals, changes over a baseline with
// two-sided Fisher p and headroom gain, pooled rows and stage curves from a rollout CSV; or, with
// --closures, where the grasps of a rollout went (analysis/closures.h).
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "analysis/closures.h"
#include "analysis/rollouts.h"
#include "cli/command.h"
#include "core/error.h"

namespace {

struct StatsOptions {
  std::string rollouts;
  std::string closures;
  std::string baseline;
  bool json = false;
};

int run_stats(const StatsOptions& o) {
  if (o.rollouts.empty() == o.closures.empty()) throw gp::UserError("give one of --rollouts and --closures");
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
      app.add_option("--rollouts", o->rollouts, "CSV with header method,task,success[,stage]");
      app.add_option("--closures", o->closures,
                     "instead: rollout's closures.csv, summarised per method and task (what the grasps took, "
                     "how far the misses were)");
      app.add_option("--baseline", o->baseline, "method to compare the others against (e.g. vanilla)");
      app.add_flag("--json", o->json, "print JSON instead of tables");
      return [o] { return run_stats(*o); };
    });

}  // namespace
