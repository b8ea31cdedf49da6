// `gazeprompt stats`: success rates with Wilson intervals, changes over a baseline with
// two-sided Fisher p and headroom gain, pooled rows and stage curves from a rollout CSV.
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "analysis/rollouts.h"
#include "cli/command.h"

namespace {

struct StatsOptions {
  std::string rollouts;
  std::string baseline;
  bool json = false;
};

int run_stats(const StatsOptions& o) {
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
      app.add_option("--rollouts", o->rollouts, "CSV with header method,task,success[,stage]")->required();
      app.add_option("--baseline", o->baseline, "method to compare the others against (e.g. vanilla)");
      app.add_flag("--json", o->json, "print JSON instead of tables");
      return [o] { return run_stats(*o); };
    });

}  // namespace
