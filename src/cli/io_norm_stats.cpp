// `gazeprompt norm-stats`: openpi's norm_stats.json from a LeRobot dataset (docs/finetune-pi0.md).
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <memory>
#include <system_error>

#include "cli/command.h"
#include "core/error.h"
#include "core/json_file.h"
#include "io/norm_stats.h"

namespace {

const bool registered = gp::cli::register_command(
    "norm-stats", "openpi's norm_stats.json (mean, std, q01, q99 of state and actions) from a dataset",
    [](CLI::App& app) {
      auto o = std::make_shared<gp::io::NormStatsOptions>();
      auto dataset = std::make_shared<std::string>();
      auto out = std::make_shared<std::string>();
      auto mask = std::make_shared<std::string>();
      app.add_option("--dataset", *dataset, "LeRobot dataset (v3.0 or v2.1)")->required();
      app.add_option("--out", *out,
                     "output norm_stats.json (replaced atomically; parent directories created)")
          ->required();
      app.add_option("--state-key", o->state_key, "state feature (openpi's 'state')")->capture_default_str();
      app.add_option("--action-key", o->action_key, "action feature (openpi's 'actions')")
          ->capture_default_str();
      app.add_option(
             "--action-horizon", o->action_horizon,
             "actions per frame: the chunk of the next H frames, clamped at the episode end (openpi's "
             "model action_horizon, e.g. 50 for pi0); 1 = the raw column")
          ->capture_default_str();
      app.add_flag("--aloha-adapt-to-pi", o->aloha_adapt_to_pi,
                   "apply AlohaInputs(adapt_to_pi=True) first (joint flips, gripper conversions)");
      app.add_option(
          "--delta-actions", *mask,
          "apply DeltaActions with openpi's make_bool_mask, e.g. 6,-1,6,-1 (use_delta_joint_actions)");
      return [o, dataset, out, mask] {
        o->dataset = *dataset;
        if (!mask->empty()) o->delta_mask = gp::io::parse_bool_mask(*mask);
        const auto doc = gp::io::compute_norm_stats(*o);
        const std::filesystem::path p(*out);
        std::error_code ec;
        if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path(), ec);
        gp::write_json_atomic(p, doc);
        std::printf("wrote %s: state [%zu], actions [%zu]\n", p.c_str(),
                    doc["norm_stats"]["state"]["mean"].size(), doc["norm_stats"]["actions"]["mean"].size());
        return 0;
      };
    });

}  // namespace
