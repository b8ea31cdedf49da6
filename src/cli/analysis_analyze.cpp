// `gazeprompt analyze anticipation|attention`: the paper's gaze-anticipation timing on a
// LeRobot dataset, and the Jensen-Shannon comparison of two sets of attention maps.
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>

#include "analysis/anticipation.h"
#include "analysis/anticipation_dataset.h"
#include "analysis/anticipation_truth.h"
#include "analysis/attention.h"
#include "cli/command.h"
#include "core/error.h"

namespace {

struct AnticipationOptions {
  std::string dataset;
  bool json = false;
  bool per_episode = false;
  std::string truth;
  gp::analysis::TruthScoreOptions truth_options;
  gp::analysis::DatasetLeadOptions lead;
};

nlohmann::json finite_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

std::string ms_text(double v) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.0f", v);
  return b;
}

int run_anticipation(const AnticipationOptions& o) {
  gp::analysis::DatasetLeadOptions lead = o.lead;
  // The change thresholds are one set of options for both anchors; only the windows differ.
  lead.release_change.changed_threshold = lead.change.changed_threshold;
  lead.release_change.static_threshold = lead.change.static_threshold;
  lead.release_change.stable_fraction = lead.change.stable_fraction;
  lead.release_change.min_pixels = lead.change.min_pixels;
  lead.release_change.ring_pixels = lead.change.ring_pixels;
  const auto samples = gp::analysis::dataset_leads(o.dataset, lead);
  const auto summary = gp::analysis::summarize_leads(samples);
  std::optional<gp::analysis::TruthScore> score;
  if (!o.truth.empty()) score = gp::analysis::score_against_truth(samples, o.truth, o.truth_options);
  if (o.json) {
    nlohmann::json j;
    if (score) {
      j["truth"] = nlohmann::json::array();
      for (const auto& k : score->kinds) {
        j["truth"].push_back({{"kind", gp::analysis::lead_kind_name(k.kind)},
                              {"planted", k.planted},
                              {"measured", k.measured},
                              {"measured_fraction", finite_or_null(k.measured_fraction)},
                              {"mean_abs_error_frames", finite_or_null(k.mean_abs_error_frames)},
                              {"median_abs_error_frames", finite_or_null(k.median_abs_error_frames)},
                              {"mean_abs_error_all_frames", finite_or_null(k.mean_abs_error_all_frames)},
                              {"anchor_median_px", finite_or_null(k.anchor_median_px)},
                              {"change_anchor_median_px", finite_or_null(k.change_anchor_median_px)}});
      }
      if (o.per_episode) {
        j["truth_events"] = nlohmann::json::array();
        for (const auto& e : score->events) {
          j["truth_events"].push_back(
              {{"episode", e.episode},
               {"kind", gp::analysis::lead_kind_name(e.kind)},
               {"frame", e.frame},
               {"planted_lead_frames", e.planted_lead_frames},
               {"measured_lead_frames",
                e.measured_lead_frames ? nlohmann::json(*e.measured_lead_frames) : nlohmann::json(nullptr)},
               {"measured_event_frame", e.measured_event_frame},
               {"miss_reason", e.miss_reason},
               {"anchor_distance_px",
                e.anchor_distance_px ? nlohmann::json(*e.anchor_distance_px) : nlohmann::json(nullptr)}});
        }
      }
    }
    j["leads"] = nlohmann::json::array();
    for (const auto& s : summary) {
      j["leads"].push_back(
          {{"task", s.task},
           {"kind", gp::analysis::lead_kind_name(s.kind)},
           {"n", s.n},
           {"excluded", s.excluded},
           {"mean_ms", std::isfinite(s.mean_ms) ? nlohmann::json(s.mean_ms) : nlohmann::json(nullptr)},
           {"median_ms",
            std::isfinite(s.median_ms) ? nlohmann::json(s.median_ms) : nlohmann::json(nullptr)}});
    }
    if (o.per_episode) {
      j["samples"] = nlohmann::json::array();
      for (const auto& s : samples) {
        j["samples"].push_back(
            {{"task", s.task},
             {"episode", s.episode},
             {"kind", gp::analysis::lead_kind_name(s.kind)},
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
    std::printf("%-44s %-9s %5lld %9lld %9s %11s\n", s.task.substr(0, 44).c_str(),
                gp::analysis::lead_kind_name(s.kind), static_cast<long long>(s.n),
                static_cast<long long>(s.excluded), ms_text(s.mean_ms).c_str(), ms_text(s.median_ms).c_str());
  }
  if (o.per_episode) {
    std::printf("\n%-8s %-9s %7s %9s  %s\n", "episode", "event", "frame", "lead_ms", "excluded");
    for (const auto& s : samples) {
      std::printf("%-8lld %-9s %7lld %9s  %s\n", static_cast<long long>(s.episode),
                  gp::analysis::lead_kind_name(s.kind), static_cast<long long>(s.event_frame),
                  s.lead_ms ? ms_text(*s.lead_ms).c_str() : "-", s.excluded_reason.c_str());
    }
  }
  if (score) {
    std::printf(
        "\nagainst %s (a miss counts in the fraction; 'all' counts a miss as its whole planted lead)\n",
        o.truth.c_str());
    std::printf("%-9s %8s %8s %9s %12s %12s %10s %10s\n", "event", "planted", "measured", "fraction",
                "mean_err_fr", "all_err_fr", "anchor_px", "change_px");
    for (const auto& k : score->kinds) {
      std::printf("%-9s %8lld %8lld %9.3f %12.2f %12.2f %10.1f %10.1f\n",
                  gp::analysis::lead_kind_name(k.kind), static_cast<long long>(k.planted),
                  static_cast<long long>(k.measured), k.measured_fraction, k.mean_abs_error_frames,
                  k.mean_abs_error_all_frames, k.anchor_median_px, k.change_anchor_median_px);
    }
    if (o.per_episode) {
      std::printf("\n%-8s %-9s %7s %9s %9s  %s\n", "episode", "event", "frame", "planted", "measured",
                  "miss");
      for (const auto& e : score->events) {
        std::printf(
            "%-8lld %-9s %7lld %9.1f %9s  %s\n", static_cast<long long>(e.episode),
            gp::analysis::lead_kind_name(e.kind), static_cast<long long>(e.frame), e.planted_lead_frames,
            e.measured_lead_frames ? std::to_string(*e.measured_lead_frames).substr(0, 6).c_str() : "-",
            e.miss_reason.c_str());
      }
    }
  }
  return 0;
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
    std::printf("%-24s %10.4f  (%zu frames, log base %s)\n", "mean", cmp.mean_jsd, cmp.frames.size(),
                o.base.c_str());
    if (!o.out.empty()) std::printf("overlays written to %s\n", o.out.c_str());
  }
  return 0;
}

const bool registered = gp::cli::register_command(
    "analyze", "Analyses: gaze anticipation timing of a dataset; attention-map divergence",
    [](CLI::App& app) {
      app.require_subcommand(1);
      auto which = std::make_shared<int>(0);
      auto ant = std::make_shared<AnticipationOptions>();
      CLI::App* a =
          app.add_subcommand("anticipation", "gaze lead before arm-movement onset and gripper events");
      a->add_option("--dataset", ant->dataset, "LeRobot dataset directory")->required();
      a->add_flag("--json", ant->json, "print {\"leads\": [...]} JSON");
      a->add_flag("--per-episode", ant->per_episode, "also list every event");
      auto& l = ant->lead;
      a->add_option("--arm", l.arm, "arm whose movement onset is measured (right|left)")
          ->capture_default_str();
      a->add_option("--joints", l.joints, "state columns for the onset (default: the arm's six joints)")
          ->delimiter(',');
      a->add_option("--grippers", l.grippers, "gripper state columns for grasp/release events")
          ->delimiter(',')
          ->capture_default_str();
      a->add_option("--velocity-threshold", l.onset.velocity_threshold, "rad/s")->capture_default_str();
      a->add_option("--consecutive", l.onset.consecutive, "frames above the threshold")
          ->capture_default_str();
      a->add_option("--movement-radius", l.movement_radius_2160, "dwell radius, px of a 2160-px image")
          ->capture_default_str();
      a->add_option("--event-radius", l.event_radius_2160, "dwell radius, px of a 2160-px image")
          ->capture_default_str();
      a->add_option("--min-dwell", l.min_dwell_frames, "frames of a sustained dwell")->capture_default_str();
      a->add_option("--release-colour-tolerance", l.release_colour_tolerance,
                    "levels; release anchor = the change that looks like the object the gripper took")
          ->capture_default_str();
      a->add_option("--camera", l.camera, "head camera feature")->capture_default_str();
      a->add_option("--state-key", l.state_key, "state feature")->capture_default_str();
      a->add_option("--gaze-key", l.gaze_key, "gaze feature")->capture_default_str();
      a->add_option("--valid-key", l.valid_key, "gaze validity feature (used when present)")
          ->capture_default_str();
      a->add_option("--closed-below", l.gripper.closed_below,
                    "gripper closed below this fraction of its episode range")
          ->capture_default_str();
      a->add_option("--open-above", l.gripper.open_above,
                    "gripper open above this fraction of its episode range")
          ->capture_default_str();
      a->add_option("--min-gripper-range", l.gripper.min_range,
                    "an episode whose gripper range is smaller has no events")
          ->capture_default_str();
      a->add_flag("!--gripper-open-low", l.gripper.open_is_high,
                  "smaller gripper value = more open (default: larger)");
      a->add_option("--event-level", l.gripper.event_level,
                    "an event's frame: where the gripper crossed this fraction of its range")
          ->capture_default_str();
      a->add_option("--change-near", l.change.near_s,
                    "grasps: s around the event skipped by the anchor's frame windows")
          ->capture_default_str();
      a->add_option("--change-far", l.change.far_s,
                    "grasps: s before/after the event where the anchor's windows end")
          ->capture_default_str();
      a->add_option("--release-near", l.release_change.near_s,
                    "releases: s skipped around the event by the anchor's windows")
          ->capture_default_str();
      a->add_option("--release-far", l.release_change.far_s,
                    "releases: s before/after the event where the windows end")
          ->capture_default_str();
      a->add_option("--change-threshold", l.change.changed_threshold,
                    "levels between the two windows' medians for a changed pixel (grasps and releases)")
          ->capture_default_str();
      a->add_option("--static-threshold", l.change.static_threshold,
                    "levels from its window's median for a settled frame")
          ->capture_default_str();
      a->add_option("--stable-fraction", l.change.stable_fraction,
                    "fraction of a window's frames that must be settled")
          ->capture_default_str();
      a->add_option("--change-min-pixels", l.change.min_pixels, "smallest changed region kept")
          ->capture_default_str();
      a->add_option("--ring-pixels", l.change.ring_pixels,
                    "width of the surround a changed region is compared with")
          ->capture_default_str();
      a->add_option("--occupied-at-event", l.occupied_at_event,
                    "anchor candidates: fraction of pixels that differ at the event from the after (grasp) / "
                    "before (release) median; 0: off")
          ->capture_default_str();
      a->add_flag("!--no-anchor-direction", l.anchor_direction,
                  "anchor candidates are not restricted to departures (grasps) / arrivals (releases)");
      a->add_flag("!--grasp-only-anchor-rules", l.release_direction_rules,
                  "apply the direction and occupancy rules to grasp anchors only");
      a->add_flag("!--no-release-colour-match", l.release_colour_match,
                  "release anchor = the largest change, not the one that looks like the grasped object");
      a->add_option("--pool-release-radius", l.pool_release_radius_2160,
                    "release anchors pooled (per-axis median) within this, px of a 2160-px image; 0: off")
          ->capture_default_str();
      a->add_flag("!--keep-pre-grasp-release-dwells", l.exclude_release_dwell_before_grasp,
                  "do not exclude a release whose dwell began before the gripper's grasp");
      a->add_option("--truth", ant->truth,
                    "score the leads against a simulator truth file (meta/sim_truth.json)");
      a->add_option("--match-frames", ant->truth_options.match_frames,
                    "--truth: max frames between a measured and a planted event")
          ->capture_default_str();
      a->add_flag("!--no-movement", l.movement, "skip the movement-onset lead");
      a->add_flag("!--no-events", l.events, "skip the gripper-event leads");
      a->callback([which] { *which = 1; });
      auto att = std::make_shared<AttentionOptions>();
      CLI::App* t =
          app.add_subcommand("attention", "Jensen-Shannon divergence of two conditions' attention maps");
      t->add_option("--a", att->a, "condition A: directory of <frame>.npy maps or one [N,H,W] .npy")
          ->required();
      t->add_option("--b", att->b, "condition B: same layout as A")->required();
      t->add_option("--out", att->out,
                    "directory for per-frame heatmap PNGs, overlay SVGs and attention.json");
      t->add_option("--frames", att->frames, "directory of <frame>.png images (default: A's directory)");
      t->add_option("--base", att->base, "logarithm base: e (nats) or 2 (bits)")->capture_default_str();
      t->add_flag("--json", att->json, "print JSON");
      t->callback([which] { *which = 2; });
      return [which, ant, att] { return *which == 1 ? run_anticipation(*ant) : run_attention(*att); };
    });

}  // namespace
