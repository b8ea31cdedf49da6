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
};

const bool registered = gp::cli::register_command(
    "info", "Summarise a LeRobot dataset (v3.0 or v2.1): features, cameras, tasks, gaze coverage",
    [](CLI::App& app) {
      auto opts = std::make_shared<InfoOptions>();
      app.add_option("dataset", opts->dataset, "dataset directory")->required();
      app.add_flag("--json", opts->json, "print one JSON object");
      return [opts] {
        auto ds = gp::io::LeRobotDataset::open(opts->dataset);
        auto summary = gp::io::describe_dataset(ds);
        const std::string text = opts->json ? summary.dump(2) + "\n" : gp::io::describe_text(summary);
        std::fputs(text.c_str(), stdout);
        return 0;
      };
    });

}  // namespace
