// `gazeprompt analyze anticipation|attention`: the paper's gaze-anticipation timing on a
// LeRobot dataset, and the Jensen-Shannon comparison of two sets of attention maps.
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>

#include "analysis/anticipation.h"
#include "analysis/attention.h"
#include "cli/command.h"
#include "core/error.h"
#ifdef GP_ANALYSIS_HAVE_IO
#include "analysis/anticipation_dataset.h"
#endif

namespace {

struct AnticipationOptions {
  std::string dataset;
  bool json = false;
  bool per_episode = false;
#ifdef GP_ANALYSIS_HAVE_IO
  gp::analysis::DatasetLeadOptions lead;
#endif
};

std::string ms_text(double v) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.0f", v);
  return b;
}

int run_anticipation(const AnticipationOptions& o) {
#ifdef GP_ANALYSIS_HAVE_IO
  const auto samples = gp::analysis::dataset_leads(o.dataset, o.lead);
  const auto summary = gp::analysis::summarize_leads(samples);
  if (o.json) {
    nlohmann::json j;
    j["leads"] = nlohmann::json::array();
    for (const auto& s : summary) {
      j["leads"].push_back({{"task", s.task}, {"kind", gp::analysis::lead_kind_name(s.kind)}, {"n", s.n},
                            {"excluded", s.excluded},
                            {"mean_ms", std::isfinite(s.mean_ms) ? nlohmann::json(s.mean_ms) : nlohmann::json(nullptr)},
                            {"median_ms", std::isfinite(s.median_ms) ? nlohmann::json(s.median_ms) : nlohmann::json(nullptr)}});
    }
    if (o.per_episode) {
      j["samples"] = nlohmann::json::array();
      for (const auto& s : samples) {
        j["samples"].push_back({{"task", s.task}, {"episode", s.episode}, {"kind", gp::analysis::lead_kind_name(s.kind)},
                                {"event_frame", s.event_frame},
                                {"lead_ms", s.lead_ms ? nlohmann::json(*s.lead_ms) : nlohmann::json(nullptr)},
                                {"excluded_reason", s.excluded_reason},
                                {"anchor", s.anchor ? nlohmann::json{s.anchor->x, s.anchor->y} : nlohmann::json(nullptr)}});
      }
    }
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%-44s %-9s %5s %9s %9s %11s\n", "task", "event", "n", "excluded", "mean_ms", "median_ms");
  for (const auto& s : summary) {
    std::printf("%-44s %-9s %5lld %9lld %9s %11s\n", s.task.substr(0, 44).c_str(), gp::analysis::lead_kind_name(s.kind),
                static_cast<long long>(s.n), static_cast<long long>(s.excluded), ms_text(s.mean_ms).c_str(),
                ms_text(s.median_ms).c_str());
  }
  if (o.per_episode) {
    std::printf("\n%-8s %-9s %7s %9s  %s\n", "episode", "event", "frame", "lead_ms", "excluded");
    for (const auto& s : samples) {
      std::printf("%-8lld %-9s %7lld %9s  %s\n", static_cast<long long>(s.episode), gp::analysis::lead_kind_name(s.kind),
                  static_cast<long long>(s.event_frame), s.lead_ms ? ms_text(*s.lead_ms).c_str() : "-",
                  s.excluded_reason.c_str());
    }
  }
  return 0;
#else
  (void)o;
  throw gp::UserError("this build has no dataset reader (gp_io); rebuild with the Arrow/FFmpeg dependencies");
#endif
}

struct AttentionOptions {
  std::string a, b, out, frames, base = "e";
  bool json = false;
};

int run_attention(const AttentionOptions& o) {
  if (o.base != "e" && o.base != "2") throw gp::UserError("--base must be 'e' or '2', got '" + o.base + "'");
  const auto base = o.base == "2" ? gp::stats::LogBase::kTwo : gp::stats::LogBase::kNatural;
  const auto maps_a = gp::analysis::load_attention_maps(o.a);
  const auto maps_b = gp::analysis::load_attention_maps(o.b);
  const auto cmp = gp::analysis::compare_attention(maps_a, maps_b, base);
  if (!o.out.empty()) {
    std::filesystem::path frames = o.frames;
    if (frames.empty() && std::filesystem::is_directory(o.a)) frames = o.a;
    gp::analysis::write_attention_outputs(o.out, maps_a, maps_b, cmp, frames);
  }
  if (o.json) {
    nlohmann::json j;
    j["base"] = o.base;
    j["mean_jsd"] = cmp.mean_jsd;
    j["frames"] = nlohmann::json::array();
    for (const auto& f : cmp.frames) j["frames"].push_back({{"name", f.name}, {"jsd", f.jsd}});
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%-24s %10s\n", "frame", "JSD");
    for (const auto& f : cmp.frames) std::printf("%-24s %10.4f\n", f.name.c_str(), f.jsd);
    std::printf("%-24s %10.4f  (%zu frames, log base %s)\n", "mean", cmp.mean_jsd, cmp.frames.size(), o.base.c_str());
    if (!o.out.empty()) std::printf("overlays written to %s\n", o.out.c_str());
  }
  return 0;
}

const bool registered = gp::cli::register_command(
    "analyze", "Analyses: gaze anticipation timing of a dataset; attention-map divergence", [](CLI::App& app) {
      app.require_subcommand(1);
      auto which = std::make_shared<int>(0);
      auto ant = std::make_shared<AnticipationOptions>();
      CLI::App* a = app.add_subcommand("anticipation", "gaze lead before arm-movement onset and gripper events");
      a->add_option("--dataset", ant->dataset, "LeRobot dataset directory")->required();
      a->add_flag("--json", ant->json, "print {\"leads\": [...]} JSON");
      a->add_flag("--per-episode", ant->per_episode, "also list every event");
#ifdef GP_ANALYSIS_HAVE_IO
      auto& l = ant->lead;
      a->add_option("--arm", l.arm, "arm whose movement onset is measured (right|left)")->capture_default_str();
      a->add_option("--joints", l.joints, "state columns for the onset (default: the arm's six joints)")->delimiter(',');
      a->add_option("--grippers", l.grippers, "gripper state columns for grasp/release events")->delimiter(',')->capture_default_str();
      a->add_option("--velocity-threshold", l.onset.velocity_threshold, "rad/s")->capture_default_str();
      a->add_option("--consecutive", l.onset.consecutive, "frames above the threshold")->capture_default_str();
      a->add_option("--movement-radius", l.movement_radius_2160, "dwell radius, px of a 2160-px image")->capture_default_str();
      a->add_option("--event-radius", l.event_radius_2160, "dwell radius, px of a 2160-px image")->capture_default_str();
      a->add_option("--min-dwell", l.min_dwell_frames, "frames of a sustained dwell")->capture_default_str();
      a->add_option("--release-colour-tolerance", l.release_colour_tolerance,
                    "levels; release anchor = the change that looks like the object the gripper took")
          ->capture_default_str();
      a->add_option("--camera", l.camera, "head camera feature")->capture_default_str();
      a->add_option("--state-key", l.state_key, "state feature")->capture_default_str();
      a->add_option("--gaze-key", l.gaze_key, "gaze feature")->capture_default_str();
      a->add_option("--change-near", l.change.near_s, "s around an event skipped by the anchor's frame windows")->capture_default_str();
      a->add_option("--change-far", l.change.far_s, "s before/after an event where the anchor's frame windows end")->capture_default_str();
      a->add_flag("!--no-movement", l.movement, "skip the movement-onset lead");
      a->add_flag("!--no-events", l.events, "skip the gripper-event leads");
#endif
      a->callback([which] { *which = 1; });
      auto att = std::make_shared<AttentionOptions>();
      CLI::App* t = app.add_subcommand("attention", "Jensen-Shannon divergence of two conditions' attention maps");
      t->add_option("--a", att->a, "condition A: directory of <frame>.npy maps or one [N,H,W] .npy")->required();
      t->add_option("--b", att->b, "condition B: same layout as A")->required();
      t->add_option("--out", att->out, "directory for per-frame heatmap PNGs, overlay SVGs and attention.json");
      t->add_option("--frames", att->frames, "directory of <frame>.png images (default: A's directory)");
      t->add_option("--base", att->base, "logarithm base: e (nats) or 2 (bits)")->capture_default_str();
      t->add_flag("--json", att->json, "print JSON");
      t->callback([which] { *which = 2; });
      return [which, ant, att] { return *which == 1 ? run_anticipation(*ant) : run_attention(*att); };
    });

}  // namespace
