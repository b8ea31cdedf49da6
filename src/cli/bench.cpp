// `gazeprompt bench ARGS...` runs `gazeprompt-bench ARGS...` (bench/main.cpp), the benchmark
// program installed beside this one, so the shipped binary links no benchmark.
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "cli/command.h"
#include "core/error.h"

namespace {

const bool registered = gp::cli::register_command(
    "bench", "Run benchmarks: forwards every argument to gazeprompt-bench (try `gazeprompt bench --list`)",
    [](CLI::App& app) {
      app.prefix_command();
      app.set_help_flag();
      return [&app]() -> int {
        std::error_code ec;
        const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
        const auto bench = (ec ? std::filesystem::path() : self.parent_path()) / "gazeprompt-bench";
        if (!std::filesystem::exists(bench))
          throw gp::UserError(bench.string() + ": not found (build the gazeprompt-bench target)");
        std::vector<std::string> args = {bench.string()};
        for (const auto& a : app.remaining()) args.push_back(a);
        std::vector<char*> argv;
        for (auto& a : args) argv.push_back(a.data());
        argv.push_back(nullptr);
        ::execv(bench.c_str(), argv.data());
        throw gp::UserError(bench.string() + ": cannot run: " + std::strerror(errno));
      };
    });

}  // namespace
