#include <memory>

#include "bench/harness.h"
#include "cli/command.h"

namespace {

struct BenchOptions {
  gp::bench::Options bench;
  std::vector<std::string> suites;
  bool list = false;
};

const bool registered = gp::cli::register_command(
    "bench", "Run benchmarks (suites: see --list); one JSON record per line with --json",
    [](CLI::App& app) {
      auto opts = std::make_shared<BenchOptions>();
      app.add_option("suites", opts->suites, "suites to run, optionally followed by suite arguments");
      app.add_flag("--json", opts->bench.json, "one JSON object per measurement per line");
      app.add_option("--repetitions", opts->bench.repetitions, "repetitions per measurement (default: per measurement)");
      app.add_option("--min-time", opts->bench.min_time_s, "seconds per repetition")->check(CLI::PositiveNumber);
      app.add_option("--filter", opts->bench.filter, "only measurements whose name contains this");
      app.add_flag("--list", opts->list, "list the suites");
      app.allow_extras(false);
      return [opts] {
        auto suites = gp::bench::registered_suites();
        if (opts->list || opts->suites.empty()) {
          for (auto& s : suites) std::printf("%-10s %s\n", s.name.c_str(), s.help.c_str());
          return 0;
        }
        gp::bench::Reporter reporter(opts->bench);
        const std::string& name = opts->suites.front();
        for (auto& s : suites) {
          if (s.name == name) {
            s.run(reporter, {opts->suites.begin() + 1, opts->suites.end()});
            return 0;
          }
        }
        throw std::invalid_argument("unknown bench suite '" + name + "' (try --list)");
      };
    });

}  // namespace
