// `gazeprompt policy-attention`: how much of a policy's language-to-vision attention lies on the
// recorded gaze of a dataset's frames (policy/policy_attention.h, docs/policy.md).
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli/command.h"
#include "policy/policy_attention.h"
#include "policy/policy_run.h"

namespace {

struct Options {
  gp::policy::GazeAttentionOptions a;
  std::string policy;
  std::string device = "cpu";
  bool json = false;
};

int run(Options& o) {
  auto runner = gp::policy::PolicyRunner::load(o.policy, o.device);
  const auto rows = gp::policy::gaze_attention(*runner, o.a);
  if (o.json) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& r : rows) {
      auto row = gp::policy::to_json(r);
      row["task"] = r.task;
      j.push_back(std::move(row));
    }
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%-6s %7s %9s %9s %10s %10s\n", "task", "frames", "overlap", "x chance", "near mass",
              "x chance");
  for (const auto& r : rows)
    std::printf("%-6s %7d %9.4f %9.2f %10.4f %10.2f\n", r.task.c_str(), r.frames, r.overlap,
                r.overlap / r.overlap_chance, r.near_mass,
                r.near_chance > 0 ? r.near_mass / r.near_chance : 0.0);
  return 0;
}

const bool registered = gp::cli::register_command(
    "policy-attention",
    "how much of a policy's language-to-vision attention lies on a dataset's recorded gaze, per task",
    [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--policy", o->policy, "policy run directory (gazeprompt policy-train)")->required();
      app.add_option("--dataset", o->a.dataset,
                     "LeRobot dataset with observation.gaze (a sim suite or an export of one)")
          ->required();
      app.add_option("--tasks", o->a.tasks, "only these tasks (t1 ... t6; default: all)");
      app.add_option("--frame-stride", o->a.frame_stride, "score frames 0, K, 2K, ... of each episode")
          ->capture_default_str();
      app.add_option("--max-frames", o->a.max_frames_per_task, "frames scored per task at most")
          ->capture_default_str();
      app.add_option("--device", o->device, "cpu | cuda | cuda:N")->capture_default_str();
      app.add_flag("--json", o->json, "print JSON instead of a table");
      return [o] { return run(*o); };
    });

}  // namespace
