#pragma once
// Anticipation timing of a LeRobot dataset (paper app:anticipation), per episode:
//   movement  T6 style: onset of the chosen arm (movement_onset on observation.state), lead to
//             the start of the final dwell within R_move of the gaze at onset;
//   grasp     T3 style: every gripper closure (gripper_events on the gripper column of each
//             selected arm); anchor = where the image changed persistently around the event
//             (window_change_centroid on the head video: the object left that place);
//             lead = event - onset of the final sustained dwell within R_event of the anchor;
//   release   the same for gripper openings (the object appeared at its placement): among the
//             persistent changes, the one that looks like what that gripper last grasped; a
//             dwell that began before that grasp is excluded (the eyes were resting there
//             already, not anticipating this release).
// Radii are in 2160-px units and scaled to the head camera's stored width. The anchors use
// images and proprioception only, never gaze.
//
// Needs observation.state (ALOHA 14-D layout unless joints/gripper columns are given),
// observation.gaze [x, y] and, optionally, observation.gaze_valid.

#include <filesystem>
#include <string>
#include <vector>

#include "analysis/anticipation.h"

namespace gp::analysis {

struct DatasetLeadOptions {
  std::string state_key = "observation.state";
  std::string gaze_key = "observation.gaze";
  std::string valid_key = "observation.gaze_valid";  // used when present
  std::string camera = "observation.images.cam_high";
  std::string arm = "right";            // movement-onset arm: right (state 0..5) or left (7..12)
  std::vector<int> joints;              // overrides the arm's six joints when non-empty
  std::vector<int> grippers = {6, 13};  // gripper columns whose events are measured
  OnsetOptions onset;
  double movement_radius_2160 = 200.0;
  double event_radius_2160 = 150.0;
  double pool_release_radius_2160 = 300.0;  // release anchors pooled within this (0: off)
  int min_dwell_frames = 5;
  GripperOptions gripper;
  ChangeOptions change;                                       // grasp anchors
  ChangeOptions release_change{.near_s = 0.3, .far_s = 1.3};  // release anchors
  // A release anchor is the changed region whose colour after the release is nearest to the
  // colour of what the same gripper last grasped (within this many levels per channel); the
  // largest change otherwise.
  double release_colour_tolerance = 60.0;
  // Anchor candidates: a grasp's are the changes that are departures (ChangeBlob::departure: the
  // place looks like its surround afterwards), a release's the arrivals, so that what another
  // arm (or this arm's own links) moved meanwhile is not taken for the object; and whose place
  // is occupied at the event frame (at least occupied_at_event of its pixels differ there from
  // the after median (grasp) / the before median (release): the gripper acts where the object
  // is; 0: off). When no change qualifies, all are candidates. The grasp anchor is the largest
  // candidate; the release anchor the colour match among them (below), else the largest.
  bool anchor_direction = true;
  double occupied_at_event = 0.5;
  bool release_direction_rules = true;  // false: the two rules above apply to grasps only
  bool release_colour_match = true;     // false: every release anchor is the largest change
  // A release whose final dwell began before the same gripper's preceding closure is excluded
  // ("dwell began before the object was grasped"); false keeps its lead.
  bool exclude_release_dwell_before_grasp = true;
  bool movement = true;
  bool events = true;
  // Negative controls only: the gaze trace is delayed by this many frames before the analysis
  // (gaze[t] := gaze[max(0, t - shift)]), which must break the recovery of known leads.
  int control_gaze_delay_frames = 0;
};

// All lead samples of the dataset, task = the episode's instruction.
std::vector<LeadSample> dataset_leads(const std::filesystem::path& root, const DatasetLeadOptions& options);

}  // namespace gp::analysis
