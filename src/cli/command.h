#pragma once
// Subcommand registry for the `gazeprompt` program. Each src/cli/<module>_<name>.cpp registers one
// subcommand at static-initialisation time; main() builds the CLI11 app from the registry.
// Subcommands only parse arguments and call library functions.
//
//   namespace {
//   const bool registered = gp::cli::register_command(
//       "render", "Draw one gaze crosshair on an image", [](CLI::App& app) {
//         auto opts = std::make_shared<Options>();
//         app.add_option("--image", opts->image, "input PNG")->required();
//         return [opts] { return run_render(*opts); };  // exit code
//       });
//   }
//
// Errors: throw gp::UserError (or any std::exception) with a message naming the file,
// field or value; main() prints "gazeprompt <cmd>: error: <message>" and exits 1.

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace gp::cli {

using Runner = std::function<int()>;
using Setup = std::function<Runner(CLI::App&)>;

struct Command {
  std::string name;
  std::string help;
  Setup setup;
};

// Adds a subcommand; returns true so it can initialise a namespace-scope constant.
bool register_command(std::string name, std::string help, Setup setup);

// All registered subcommands, sorted by name.
std::vector<Command> registered_commands();

}  // namespace gp::cli
