// Proof on the synthetic suite (engineer "sim"): the measured leads recover the leads the
// simulator planted (meta/sim_truth.json) within 2 frames on average, and a gaze trace delayed
// by 10 frames (negative control) does not, for movement, grasp and release leads. Runs
// `gazeprompt sim`; skipped when the binary has no `sim` command.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <vector>
#include <unistd.h>

#include "analysis/anticipation_dataset.h"
#include "support/prerequisite.h"

namespace gp::analysis {
namespace {
namespace fs = std::filesystem;

struct Score {
  std::map<std::string, double> err_sum;  // by kind
  std::map<std::string, int> matched, planted;
  std::map<std::string, std::vector<double>> anchor_err;  // px from sim_truth's anchor_px, by kind
  double mean(const std::string& k) const { return matched.count(k) && matched.at(k) ? err_sum.at(k) / matched.at(k) : 1e9; }
};

Score score(const fs::path& ds, const nlohmann::json& truth, int delay) {
  DatasetLeadOptions o;
  o.control_gaze_delay_frames = delay;
  const auto samples = dataset_leads(ds, o);
  Score s;
  for (const auto& ep : truth["episodes"]) {
    const std::int64_t index = ep["episode_index"];
    const double fps = ep["fps"];
    auto add = [&](const std::string& kind, LeadKind lk, std::int64_t frame, double planted_s,
                   const nlohmann::json& anchor_px) {
      ++s.planted[kind];
      const LeadSample* best = nullptr;
      for (const auto& m : samples) {
        if (m.episode != index || m.kind != lk || !m.lead_ms) continue;
        if (std::abs(m.event_frame - frame) > 3) continue;
        if (!best || std::abs(m.event_frame - frame) < std::abs(best->event_frame - frame)) best = &m;
      }
      if (!best) return;
      ++s.matched[kind];
      s.err_sum[kind] += std::abs(*best->lead_ms / 1000.0 - planted_s) * fps;
      if (best->anchor && anchor_px.is_array()) {
        s.anchor_err[kind].push_back(std::hypot(best->anchor->x - anchor_px[0].get<double>(), best->anchor->y - anchor_px[1].get<double>()));
      }
    };
    const auto& mo = ep["movement_onset"];
    if (!mo["planted_lead_s"].is_null() && !mo["frame"].is_null()) {
      add("movement", LeadKind::kMovement, mo["frame"].get<std::int64_t>(), mo["planted_lead_s"].get<double>(), nullptr);
    }
    for (const auto& ev : ep["events"]) {
      if (ev["planted_lead_s"].is_null()) continue;
      const bool grasp = ev["type"] == "grasp";
      add(grasp ? "grasp" : "release", grasp ? LeadKind::kGrasp : LeadKind::kRelease, ev["frame"].get<std::int64_t>(),
          ev["planted_lead_s"].get<double>(), ev["anchor_px"]);
    }
  }
  return s;
}

// Generates a small t3+t6 suite once per test binary run.
struct Suite {
  fs::path dir, ds;
  nlohmann::json truth;
  ~Suite() {
    if (!dir.empty() && std::getenv("GP_KEEP_TEST_DATA") == nullptr) fs::remove_all(dir);
  }
};

const Suite* suite() {
  static std::unique_ptr<Suite> s = [] {
    std::unique_ptr<Suite> out;
    const char* bin = std::getenv("GP_BIN_DIR");
    if (bin == nullptr) return out;
    const std::string gp = std::string(bin) + "/gazeprompt";
    if (std::system((gp + " sim --help >/dev/null 2>&1").c_str()) != 0) return out;
    out = std::make_unique<Suite>();
    out->dir = fs::temp_directory_path() / ("gp_anticipation_sim_" + std::to_string(::getpid()));
    fs::remove_all(out->dir);
    fs::create_directories(out->dir);
    out->ds = out->dir / "suite";
    if (std::system((gp + " sim --out " + out->ds.string() + " --tasks t3,t6 --episodes-per-task 3 --quiet").c_str()) != 0) {
      return std::unique_ptr<Suite>();
    }
    std::ifstream in(out->ds / "meta" / "sim_truth.json");
    out->truth = nlohmann::json::parse(in);
    return out;
  }();
  return s.get();
}

void check_kind(const std::string& kind) {
  const Suite* s = suite();
  GP_REQUIRE(s != nullptr, "a working `gazeprompt sim` in GP_BIN_DIR");
  const Score good = score(s->ds, s->truth, 0);
  const Score control = score(s->ds, s->truth, 10);
  std::printf("%-8s planted %2d matched %2d mean |error| %.2f frames; delayed-gaze control matched %2d error %.2f\n",
              kind.c_str(), good.planted.count(kind) ? good.planted.at(kind) : 0,
              good.matched.count(kind) ? good.matched.at(kind) : 0, good.mean(kind),
              control.matched.count(kind) ? control.matched.at(kind) : 0, control.mean(kind));
  ASSERT_GT(good.planted.count(kind) ? good.planted.at(kind) : 0, 0) << kind;
  EXPECT_GE(good.matched.count(kind) ? good.matched.at(kind) : 0, (good.planted.at(kind) * 3 + 3) / 4)
      << kind << ": too few events measured";
  EXPECT_LT(good.mean(kind), 2.0) << kind;
  EXPECT_GT(control.mean(kind), 4.0) << kind << ": the control should not recover the planted leads";
  if (kind != "movement") {
    // The image-change anchors themselves: their median distance from the planted anchor must
    // be well inside the event radius (150 px of 2160, scaled to the head width).
    std::vector<double> e = good.anchor_err.count(kind) ? good.anchor_err.at(kind) : std::vector<double>{};
    ASSERT_FALSE(e.empty()) << kind << ": no anchors";
    std::sort(e.begin(), e.end());
    const double median = e[e.size() / 2];
    const double radius = 150.0 * s->truth["episodes"][0]["head_size"].get<double>() / 2160.0;
    std::printf("%-8s anchors: median distance to sim_truth anchor_px %.1f px (event radius %.1f px)\n", kind.c_str(), median, radius);
    EXPECT_LT(median, 0.5 * radius) << kind;
  }
}

TEST(AnticipationSim, RecoversPlantedMovementLeads) { check_kind("movement"); }

TEST(AnticipationSim, RecoversPlantedGraspLeads) { check_kind("grasp"); }

TEST(AnticipationSim, RecoversPlantedReleaseLeads) { check_kind("release"); }

}  // namespace
}  // namespace gp::analysis
