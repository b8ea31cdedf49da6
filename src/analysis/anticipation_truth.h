#pragma once
// Scores measured anticipation leads (anticipation.h / anticipation_dataset.h) against the leads
// a simulator planted (`gazeprompt sim`'s meta/sim_truth.json, docs/sim.md), so the analysis's
// accuracy can be stated on suites its rules were never fitted on.
//
// Matching, per episode and kind: every planted event (truth entries whose planted_lead_s is not
// null: the movement onset, each grasp and release) is paired with the measured sample of the
// same kind (and, for grasps/releases, the same gripper column: truth arm "right" -> column
// `right_gripper`, "left" -> `left_gripper`) whose event frame is nearest, within
// `match_frames`; each measured sample pairs with at most one planted event (planted events are
// taken in time order). A planted event counts as *measured* when its pair has a lead; otherwise
// it is a *miss*, with the reason (the pair's exclusion reason, or "no event detected").
//
// Per kind the score gives the measured fraction (measured / planted: a miss lowers it, it is
// never dropped from the denominator), the mean and median |measured - planted| lead over the
// measured events, and the mean over ALL planted events with a miss counted as an error of its
// whole planted lead (the analysis claimed no anticipation for it). Leads are in frames.
//
// Errors: gp::UserError naming the file and the field for an unreadable or malformed truth file.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "analysis/anticipation.h"

namespace gp::analysis {

struct TruthScoreOptions {
  int match_frames = 3;   // max |measured event frame - planted event frame|
  int right_gripper = 6;  // ALOHA layout
  int left_gripper = 13;
};

struct TruthEvent {
  std::int64_t episode = 0;
  LeadKind kind = LeadKind::kMovement;
  std::int64_t frame = 0;  // the truth's event frame
  double planted_lead_frames = 0.0;
  std::optional<double> measured_lead_frames;  // empty: a miss
  std::int64_t measured_event_frame = -1;      // the paired sample's frame, -1 when none
  std::string miss_reason;
  std::optional<double> anchor_distance_px;         // grasp/release: measured anchor to truth anchor_px
  std::optional<double> change_anchor_distance_px;  // the same for the anchor before release pooling
};

struct TruthKindScore {
  LeadKind kind = LeadKind::kMovement;
  std::int64_t planted = 0;
  std::int64_t measured = 0;
  double measured_fraction = 0.0;          // NaN when planted == 0
  double mean_abs_error_frames = 0.0;      // over measured events; NaN when none
  double median_abs_error_frames = 0.0;    // over measured events; NaN when none
  double mean_abs_error_all_frames = 0.0;  // over all planted, a miss = its planted lead; NaN when none
  std::int64_t anchors = 0;                // measured events with an anchor distance
  double anchor_median_px = 0.0;           // NaN when anchors == 0
  double change_anchor_median_px = 0.0;    // before release pooling (= anchor_median_px for grasps)
};

struct TruthScore {
  std::vector<TruthEvent> events;     // every planted event, by episode then time
  std::vector<TruthKindScore> kinds;  // movement, grasp, release (those with planted events)
};

// Planted leads are converted to frames with each truth episode's own fps.
TruthScore score_against_truth(const std::vector<LeadSample>& samples,
                               const std::filesystem::path& sim_truth_json,
                               const TruthScoreOptions& options = {});

}  // namespace gp::analysis
