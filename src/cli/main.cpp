#include <algorithm>
#include <cstdio>
#include <exception>
#include <map>
#include <memory>
#include <string>

#include "cli/command.h"
#include "core/cpu_features.h"
#include "core/version.h"

namespace gp::cli {
namespace {
std::vector<Command>& registry() {
  static std::vector<Command> commands;
  return commands;
}
}  // namespace

bool register_command(std::string name, std::string help, Setup setup) {
  registry().push_back({std::move(name), std::move(help), std::move(setup)});
  return true;
}

std::vector<Command> registered_commands() {
  auto commands = registry();
  std::sort(commands.begin(), commands.end(),
            [](const Command& a, const Command& b) { return a.name < b.name; });
  return commands;
}

}  // namespace gp::cli

int main(int argc, char** argv) {
  CLI::App app{"gazeprompt: eye-tracker-supervised gaze prompting for VLA policies"};
  app.require_subcommand(0, 1);
  bool show_version = false;
  app.add_flag("--version", show_version,
               "print the version, the git commit it was built from and the CPU kernels inference uses");

  std::map<CLI::App*, gp::cli::Runner> runners;
  for (const auto& command : gp::cli::registered_commands()) {
    CLI::App* sub = app.add_subcommand(command.name, command.help);
    runners[sub] = command.setup(*sub);
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (show_version) {
    std::printf("gazeprompt %s (commit %s)\n", gp::version(), gp::git_commit());
    const gp::CpuFeatures& cpu = gp::cpu_features();
    std::printf("cpu: avx512f %s, avx512_bf16 %s, amx_bf16 %s, amx_int8 %s\n", cpu.avx512f ? "yes" : "no",
                cpu.avx512_bf16 ? "yes" : "no", cpu.amx_bf16 ? "yes" : "no", cpu.amx_int8 ? "yes" : "no");
    // The CPUID side of model::PackedLinear::supported() (which also asks libtorch), without
    // pulling libtorch's headers into main.
    const char* gemm = cpu.amx_bf16 && cpu.avx512_bf16 ? "oneDNN + packed AMX GEMMs" : "oneDNN";
    std::printf("predictor inference on the cpu: %s (--fp32 forces float32)\n",
                cpu.fast_bf16() ? ("bf16 through " + std::string(gemm) + ", " + cpu.bf16_unit()).c_str()
                                : "fp32 (no fast bf16 unit)");
    return 0;
  }
  for (auto& [sub, run] : runners) {
    if (!sub->parsed()) continue;
    try {
      return run();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "gazeprompt %s: error: %s\n", sub->get_name().c_str(), e.what());
      return 1;
    }
  }
  std::fputs(app.help().c_str(), stdout);
  return 0;
}
