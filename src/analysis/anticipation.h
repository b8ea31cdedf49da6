#pragma once
// Anticipation timing (paper app:anticipation): how long before a robot event the operator's
// gaze settles at the place that event concerns. Pure computations on per-frame arrays, so
// they can be tested (and reused) without datasets; anticipation_dataset.h applies them to a
// LeRobot dataset.
//
// Conventions: frames are indices 0..T-1 at `fps` frames per second; gaze is in pixels of the
// stored head image (core/image.h); radii are given in pixels of the same image (scale the
// paper's 2160-px values by width / 2160). Leads are in frames (>= 0: gaze before the event)
// and converted to ms as lead * 1000 / fps.

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/image.h"

namespace gp::analysis {

// --- movement onset (T6 style) ---------------------------------------------------------

struct OnsetOptions {
  double velocity_threshold = 0.5;  // rad/s, max |joint velocity| over the chosen joints
  int consecutive = 3;              // frames in a row above the threshold
};

// First frame t of the first run of `consecutive` frames whose max absolute joint velocity
// exceeds the threshold. state: [T, dim] row-major; joints: column indices into it. Velocity of
// frame t is (state[t] - state[t-1]) * fps, for t >= 1 (frame 0 has none). nullopt: no onset.
std::optional<std::int64_t> movement_onset(std::span<const double> state, std::int64_t dim,
                                           std::span<const int> joints, double fps,
                                           const OnsetOptions& options = {});

// Start of the final continuous dwell within `radius` px of `centre` that contains frame `t`:
// the smallest s <= t such that every frame in [s, t] is within the radius. Frames whose
// `valid` entry is false (tracker dropout; empty span = all valid) neither break nor count as
// leaving the dwell. nullopt when frame t itself is outside the radius.
std::optional<std::int64_t> dwell_start_containing(std::span<const Vec2> gaze,
                                                   std::span<const std::uint8_t> valid, std::int64_t t,
                                                   Vec2 centre, double radius);

// Movement lead of one episode: onset t (movement_onset), g0 = gaze at t (the last valid
// sample at or before t), s = dwell_start_containing(g0, radius); lead = t - s frames.
// Excluded (reason set, no lead) when there is no onset, no valid gaze, or the dwell is
// already ongoing at the first valid frame of the recording.
struct LeadResult {
  std::optional<std::int64_t> event_frame;
  std::optional<std::int64_t> lead_frames;
  std::string excluded_reason;
};
LeadResult movement_lead(std::span<const double> state, std::int64_t dim, std::span<const int> joints,
                         double fps, std::span<const Vec2> gaze, std::span<const std::uint8_t> valid,
                         double radius, const OnsetOptions& options = {});

// --- gripper events (T3 style) ---------------------------------------------------------

struct GripperEvent {
  enum class Kind { kGrasp, kRelease } kind = Kind::kGrasp;
  std::int64_t frame = 0;  // first frame past the threshold (closed for grasps, open for releases)
};

struct GripperOptions {
  // Thresholds as fractions of the episode's gripper range [min, max] (hysteresis): the gripper
  // counts as closed below `closed_below` and open above `open_above`.
  double closed_below = 0.45;
  double open_above = 0.55;
  double min_range = 0.05;   // an episode whose gripper range is smaller has no events
  bool open_is_high = true;  // ALOHA: larger value = more open
  // Where an event is placed: the thresholds decide THAT the state changed (no chatter); the
  // event's frame is where the signal crossed this fraction of the range on its way there (the
  // first frame of the run of frames beyond it that leads to the threshold crossing, and no
  // earlier than the frame after the previous event). Must lie in [closed_below, open_above].
  double event_level = 0.5;
};

// Close (grasp) and open (release) events of one gripper signal, in time order. The initial
// state is whatever the first frame is; an event is each change of state, placed at its
// event_level crossing.
std::vector<GripperEvent> gripper_events(std::span<const double> gripper, const GripperOptions& options = {});

// Onset of the final sustained dwell near `anchor` before `event_frame`: among the maximal runs
// of consecutive frames with gaze within `radius` px of the anchor that start at or before the
// event and last at least `min_frames` frames (counting frames after the event too), the one
// that starts last; returns its first frame. Invalid frames (valid[t] == 0) are skipped (they
// neither extend nor break a run). nullopt when there is none.
std::optional<std::int64_t> final_dwell_onset(std::span<const Vec2> gaze, std::span<const std::uint8_t> valid,
                                              std::int64_t event_frame, Vec2 anchor, double radius,
                                              int min_frames);

// --- image-difference anchors ------------------------------------------------------------

struct DiffOptions {
  int threshold = 40;  // per-pixel max |channel difference| counted as changed
  int min_pixels = 4;  // smaller blobs are noise
};

// Centroid (pixel coordinates of core/image.h) of the largest 8-connected region of pixels
// that differ between two equally sized frames; nullopt when nothing changed enough. Used as a
// gaze-independent anchor: the region that changes around a grasp is where the object was,
// around a release where it was put down.
std::optional<Vec2> largest_change_centroid(const ImageRGB8& before, const ImageRGB8& after,
                                            const DiffOptions& options = {});

// Persistent change around an event, from two windows of head frames: `before` = frames
// [event - far, event - near), `after` = frames (event + near, event + far] (near skips the
// frames where the arm covers the site; far reaches back to before the reach starts and on to
// after the arm has left). Per pixel and channel the median of each window is its settled
// appearance; a pixel counts as changed when the two medians differ by more than
// changed_threshold and, in each window, at least stable_fraction of the frames lie within
// static_threshold of that window's median (the arm passes through a pixel, an object that was
// taken away (grasp) or put down (release) stays). Returns the centroid of the largest
// 8-connected changed region, or nullopt (fewer than min_pixels, or an empty window). All frames
// must have the same size. Gaze is not used.
struct ChangeOptions {
  double near_s = 0.4;
  double far_s = 2.0;
  int changed_threshold = 40;  // max |channel difference| between the medians for "changed"
  int static_threshold = 20;   // max |channel difference| to the median for "settled"
  double stable_fraction = 0.6;
  int min_pixels = 4;
  int ring_pixels = 2;  // width of the surround each changed region is compared with (ChangeBlob)
};
std::optional<Vec2> window_change_centroid(std::span<const ImageRGB8> before,
                                           std::span<const ImageRGB8> after,
                                           const ChangeOptions& options = {});

// All changed regions of the same comparison (at least min_pixels each), largest first, with
// the mean colour of each region in the `before` and `after` medians (RGB, 0..255), and the
// mean colour of its surround (the unchanged pixels within ring_pixels of it, 8-connected
// dilation) in each median.
struct ChangeBlob {
  Vec2 centroid;
  std::int64_t pixels = 0;
  std::array<double, 3> before_rgb{0, 0, 0}, after_rgb{0, 0, 0};
  std::array<double, 3> before_ring_rgb{0, 0, 0}, after_ring_rgb{0, 0, 0};
  std::int64_t ring = 0;  // surround pixels (0: none, the ring colours are meaningless)
  // With an event frame: the fraction of the region's pixels where that frame differs from the
  // before / after median by more than changed_threshold (NaN without one). The event happens at
  // its anchor, so the anchor's place is still occupied at the event (object or hand there:
  // differs from the after median for a grasp, from the before median for a release).
  double event_differs_before = 0.0, event_differs_after = 0.0;
  // Something left this place: afterwards the region looks more like its surround than it did
  // before (a departure, what a grasp leaves behind); otherwise something arrived (a release).
  bool departure() const;
};
std::vector<ChangeBlob> window_change_blobs(std::span<const ImageRGB8> before,
                                            std::span<const ImageRGB8> after,
                                            const ChangeOptions& options = {},
                                            const ImageRGB8* event = nullptr);

// Largest per-channel absolute difference of two mean colours.
double colour_distance(const std::array<double, 3>& a, const std::array<double, 3>& b);

// --- summaries ---------------------------------------------------------------------------

enum class LeadKind { kMovement, kGrasp, kRelease };
const char* lead_kind_name(LeadKind kind);  // "movement", "grasp", "release"

struct LeadSample {
  std::string task;
  std::int64_t episode = 0;
  LeadKind kind = LeadKind::kMovement;
  std::int64_t event_frame = 0;
  std::optional<double> lead_ms;        // empty: excluded
  std::string excluded_reason;          // why, when excluded ("dwell ongoing at start", "no onset", ...)
  std::optional<Vec2> anchor;           // grasp/release: the image-change anchor (head px), when found
  int gripper = -1;                     // grasp/release: the gripper state column; -1 for movement
  std::optional<Vec2> change_anchor{};  // the change's own centroid, before release pooling
};

struct LeadSummary {
  std::string task;
  LeadKind kind = LeadKind::kMovement;
  std::int64_t n = 0;         // samples with a lead
  std::int64_t excluded = 0;  // samples without
  double mean_ms = 0.0;       // NaN when n == 0
  double median_ms = 0.0;     // NaN when n == 0
};

// One summary per (task, kind), in order of first appearance.
std::vector<LeadSummary> summarize_leads(const std::vector<LeadSample>& samples);

}  // namespace gp::analysis
