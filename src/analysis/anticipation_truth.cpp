#include "analysis/anticipation_truth.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_file.h"

namespace gp::analysis {
namespace {

const nlohmann::json& field(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) throw UserError(where + ": missing field '" + key + "'");
  return j.at(key);
}

double number(const nlohmann::json& j, const char* key, const std::string& where) {
  const auto& v = field(j, key, where);
  if (!v.is_number()) throw UserError(where + ": field '" + key + "' must be a number, got " + v.dump());
  return v.get<double>();
}

struct Planted {
  LeadKind kind;
  int gripper;  // -1 for movement
  std::int64_t frame;
  double lead_frames;
  std::optional<Vec2> anchor;
};

double median_of(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

}  // namespace

TruthScore score_against_truth(const std::vector<LeadSample>& samples, const std::filesystem::path& path,
                               const TruthScoreOptions& o) {
  const nlohmann::json truth = read_json_file(path);
  const std::string file = path.string();
  const auto& episodes = field(truth, "episodes", file);
  if (!episodes.is_array()) throw UserError(file + ": field 'episodes' must be an array");
  TruthScore score;
  for (std::size_t k = 0; k < episodes.size(); ++k) {
    const auto& ep = episodes[k];
    const std::string where = file + ": episodes[" + std::to_string(k) + "]";
    const auto index = static_cast<std::int64_t>(number(ep, "episode_index", where));
    const double fps = number(ep, "fps", where);
    if (!(fps > 0)) throw UserError(where + ": fps must be positive, got " + std::to_string(fps));
    std::vector<Planted> planted;
    const auto& mo = field(ep, "movement_onset", where);
    if (!field(mo, "planted_lead_s", where + ".movement_onset").is_null() &&
        !field(mo, "frame", where + ".movement_onset").is_null()) {
      planted.push_back({LeadKind::kMovement, -1,
                         static_cast<std::int64_t>(number(mo, "frame", where + ".movement_onset")),
                         number(mo, "planted_lead_s", where + ".movement_onset") * fps, std::nullopt});
    }
    const auto& events = field(ep, "events", where);
    for (std::size_t i = 0; i < events.size(); ++i) {
      const auto& ev = events[i];
      const std::string w = where + ".events[" + std::to_string(i) + "]";
      if (field(ev, "planted_lead_s", w).is_null()) continue;
      const std::string type = field(ev, "type", w).get<std::string>();
      const std::string arm = field(ev, "arm", w).get<std::string>();
      if (type != "grasp" && type != "release")
        throw UserError(w + ": type must be grasp or release, got '" + type + "'");
      if (arm != "right" && arm != "left")
        throw UserError(w + ": arm must be right or left, got '" + arm + "'");
      std::optional<Vec2> anchor;
      const auto& a = field(ev, "anchor_px", w);
      if (a.is_array() && a.size() == 2) anchor = Vec2{a[0].get<double>(), a[1].get<double>()};
      planted.push_back({type == "grasp" ? LeadKind::kGrasp : LeadKind::kRelease,
                         arm == "right" ? o.right_gripper : o.left_gripper,
                         static_cast<std::int64_t>(number(ev, "frame", w)),
                         number(ev, "planted_lead_s", w) * fps, anchor});
    }
    std::stable_sort(planted.begin(), planted.end(),
                     [](const Planted& a, const Planted& b) { return a.frame < b.frame; });
    std::vector<const LeadSample*> pool;
    for (const LeadSample& s : samples)
      if (s.episode == index) pool.push_back(&s);
    std::vector<bool> used(pool.size(), false);
    for (const Planted& p : planted) {
      TruthEvent te{index, p.kind, p.frame, p.lead_frames, std::nullopt, -1, "", std::nullopt, std::nullopt};
      std::size_t best = pool.size();
      for (std::size_t j = 0; j < pool.size(); ++j) {
        const LeadSample& s = *pool[j];
        if (used[j] || s.kind != p.kind || (p.gripper >= 0 && s.gripper != p.gripper)) continue;
        const std::int64_t d = std::abs(s.event_frame - p.frame);
        if (d > o.match_frames) continue;
        if (best == pool.size() || d < std::abs(pool[best]->event_frame - p.frame)) best = j;
      }
      if (best == pool.size()) {
        te.miss_reason = "no event detected";
      } else {
        used[best] = true;
        const LeadSample& s = *pool[best];
        te.measured_event_frame = s.event_frame;
        if (s.lead_ms) {
          te.measured_lead_frames = *s.lead_ms * fps / 1000.0;
          if (s.anchor && p.anchor)
            te.anchor_distance_px = std::hypot(s.anchor->x - p.anchor->x, s.anchor->y - p.anchor->y);
          if (s.change_anchor && p.anchor) {
            te.change_anchor_distance_px =
                std::hypot(s.change_anchor->x - p.anchor->x, s.change_anchor->y - p.anchor->y);
          }
        } else {
          te.miss_reason = s.excluded_reason.empty() ? "excluded" : s.excluded_reason;
        }
      }
      score.events.push_back(te);
    }
  }
  for (LeadKind kind : {LeadKind::kMovement, LeadKind::kGrasp, LeadKind::kRelease}) {
    TruthKindScore ks;
    ks.kind = kind;
    std::vector<double> err, anchors, change_anchors;
    double all = 0.0;
    for (const TruthEvent& e : score.events) {
      if (e.kind != kind) continue;
      ++ks.planted;
      if (e.measured_lead_frames) {
        ++ks.measured;
        err.push_back(std::abs(*e.measured_lead_frames - e.planted_lead_frames));
        all += err.back();
        if (e.anchor_distance_px) anchors.push_back(*e.anchor_distance_px);
        if (e.change_anchor_distance_px) change_anchors.push_back(*e.change_anchor_distance_px);
      } else {
        all += std::abs(e.planted_lead_frames);
      }
    }
    if (ks.planted == 0) continue;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    ks.measured_fraction = static_cast<double>(ks.measured) / static_cast<double>(ks.planted);
    double sum = 0.0;
    for (double x : err) sum += x;
    ks.mean_abs_error_frames = err.empty() ? nan : sum / static_cast<double>(err.size());
    ks.median_abs_error_frames = median_of(err);
    ks.mean_abs_error_all_frames = all / static_cast<double>(ks.planted);
    ks.anchors = static_cast<std::int64_t>(anchors.size());
    ks.anchor_median_px = median_of(anchors);
    ks.change_anchor_median_px = median_of(change_anchors);
    score.kinds.push_back(ks);
  }
  return score;
}

}  // namespace gp::analysis
