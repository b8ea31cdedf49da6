#include <cstdio>
#include <memory>
#include <string>

#include "cli/command.h"
#include "io/dataset_info.h"
#include "io/lerobot.h"

namespace {

struct InfoOptions {
  std::string dataset;
  bool json = false;
  bool check = false;
};

const bool registered = gp::cli::register_command(
    "info",
    "Summarise a LeRobot dataset (v3.0 or v2.1): features, cameras, tasks, gaze coverage; checks the files "
    "agree with meta/info.json and exits 1 naming every mismatch",
    [](CLI::App& app) {
      auto opts = std::make_shared<InfoOptions>();
      app.add_option("dataset", opts->dataset, "dataset directory")->required();
      app.add_flag("--json", opts->json, "print one JSON object (with a \"problems\" list)");
      app.add_flag("--check", opts->check,
                   "also decode every frame of every video (default: every episode's columns, each camera's "
                   "first frame)");
      return [opts] {
        auto ds = gp::io::LeRobotDataset::open(opts->dataset);
        auto summary = gp::io::describe_dataset(
            ds, opts->check ? gp::io::InfoDepth::kEveryFile : gp::io::InfoDepth::kSummary);
        const std::string text = opts->json ? summary.dump(2) + "\n" : gp::io::describe_text(summary);
        std::fputs(text.c_str(), stdout);
        const auto& problems = summary["problems"];
        if (problems.empty()) return 0;
        std::fprintf(stderr, "gazeprompt info: %zu problem(s) in %s\n", problems.size(),
                     opts->dataset.c_str());
        return 1;
      };
    });

}  // namespace
