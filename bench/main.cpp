// `gazeprompt-bench`: the benchmark program (as llama.cpp's llama-bench), so the shipped
// `gazeprompt` does not link every benchmark. `gazeprompt bench ARGS...` runs this program, found
// beside the `gazeprompt` binary, with the same ARGS.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "bench/harness.h"
#include "core/error.h"
#include "core/version.h"

int main(int argc, char** argv) {
  CLI::App app("gazeprompt-bench: benchmarks (suites: see --list); one JSON record per line with --json",
               "gazeprompt-bench");
  gp::bench::Options options;
  std::vector<std::string> suites;
  bool list = false;
  app.add_option("suites", suites, "suite to run, optionally followed by suite arguments");
  app.add_flag("--json", options.json, "one JSON object per measurement per line");
  app.add_option("--repetitions", options.repetitions,
                 "repetitions per measurement (default: per measurement)");
  app.add_option("--min-time", options.min_time_s, "seconds per repetition")->check(CLI::PositiveNumber);
  app.add_option("--filter", options.filter, "only measurements whose name contains this");
  app.add_flag("--list", list, "list the suites");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    auto registered = gp::bench::registered_suites();
    if (list || suites.empty()) {
      for (auto& s : registered) std::printf("%-10s %s\n", s.name.c_str(), s.help.c_str());
      return 0;
    }
    gp::bench::Reporter reporter(options);
    for (auto& s : registered) {
      if (s.name == suites.front()) {
        s.run(reporter, {suites.begin() + 1, suites.end()});
        return 0;
      }
    }
    throw gp::UserError("unknown bench suite '" + suites.front() + "' (try --list)");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gazeprompt-bench (%s): error: %s\n", gp::git_commit(), e.what());
    return 1;
  }
}
