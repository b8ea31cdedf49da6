#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <vector>

#include "analysis/anticipation.h"
#include "analysis/anticipation_truth.h"
#include "core/error.h"

namespace gp::analysis {
namespace {

constexpr double kFps = 30.0;

// One synthetic T6-style episode: the arm rests, then from `onset` its first joint moves at
// 1.5 rad/s; gaze saccades between random far points every 8-20 frames, then settles (with
// 15-px jitter) near `target` from `onset - lead` onwards.
struct Episode {
  std::vector<double> state;  // [T, 14]
  std::vector<Vec2> gaze;
  std::int64_t onset = 0;
  std::int64_t lead = 0;
};

Episode make_episode(std::mt19937& rng, std::int64_t frames, std::int64_t onset, std::int64_t lead,
                     Vec2 target) {
  Episode e;
  e.onset = onset;
  e.lead = lead;
  e.state.assign(static_cast<std::size_t>(frames) * 14, 0.0);
  std::normal_distribution<double> tremor(0.0, 0.001);
  std::normal_distribution<double> jitter(0.0, 5.0);
  std::uniform_real_distribution<double> coord(0.0, 224.0);
  std::uniform_int_distribution<int> hold(8, 20);
  for (std::int64_t t = 0; t < frames; ++t) {
    for (int j = 0; j < 14; ++j) e.state[t * 14 + j] = tremor(rng);
    if (t >= onset) e.state[t * 14 + 0] += 1.5 * static_cast<double>(t - onset + 1) / kFps;
  }
  Vec2 fix{coord(rng), coord(rng)};
  int left = hold(rng);
  for (std::int64_t t = 0; t < frames; ++t) {
    if (t >= onset - lead) {
      fix = target;
    } else if (--left <= 0) {
      do {
        fix = {coord(rng), coord(rng)};
      } while (std::hypot(fix.x - target.x, fix.y - target.y) < 60.0);
      left = hold(rng);
    }
    e.gaze.push_back({fix.x + jitter(rng), fix.y + jitter(rng)});
  }
  return e;
}

const std::vector<int> kRightArm = {0, 1, 2, 3, 4, 5};

TEST(Anticipation, MovementOnsetNeedsThreeFramesAboveThreshold) {
  // 1-D "state" as dim 1: velocity = diff * fps. Spikes of 1 or 2 frames do not count.
  std::vector<double> s(40, 0.0);
  s[5] = 0.1;  // one-frame spike: velocity 3 at t=5 and -3 at t=6 (two frames), then 0
  for (int t = 20; t < 40; ++t) s[t] = (t - 19) * 0.02;  // 0.6 rad/s from t = 20
  const std::vector<int> j0 = {0};
  EXPECT_EQ(movement_onset(s, 1, j0, kFps), 20);
  OnsetOptions high;
  high.velocity_threshold = 0.7;
  EXPECT_EQ(movement_onset(s, 1, j0, kFps, high), std::nullopt);
  OnsetOptions two;
  two.consecutive = 2;
  EXPECT_EQ(movement_onset(s, 1, j0, kFps, two), 5);
}

TEST(Anticipation, RecoversPlantedMovementLeads) {
  std::mt19937 rng(7);
  const double radius = 200.0 * 224.0 / 2160.0;  // the paper's R at 224 px
  double abs_err = 0.0;
  int n = 0;
  for (int ep = 0; ep < 40; ++ep) {
    const std::int64_t lead = 10 + ep % 25;
    auto e = make_episode(rng, 150, 60 + ep % 30, lead, {112.0 + ep, 90.0});
    const auto r = movement_lead(e.state, 14, kRightArm, kFps, e.gaze, {}, radius);
    ASSERT_TRUE(r.event_frame.has_value());
    EXPECT_EQ(*r.event_frame, e.onset);
    ASSERT_TRUE(r.lead_frames.has_value()) << r.excluded_reason;
    abs_err += std::abs(double(*r.lead_frames - e.lead));
    ++n;
  }
  EXPECT_LT(abs_err / n, 2.0);
}

TEST(Anticipation, NegativeControlGazeUnrelatedToMovement) {
  // Control: the same episodes with the gaze trace of another episode (planted for a
  // different onset). The measured leads must not match the planted ones.
  std::mt19937 rng(11);
  const double radius = 200.0 * 224.0 / 2160.0;
  std::vector<Episode> eps;
  for (int ep = 0; ep < 30; ++ep)
    eps.push_back(make_episode(rng, 150, 40 + (ep * 37) % 60, 12 + ep % 20, {60.0 + 5 * ep, 150.0}));
  double abs_err = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < eps.size(); ++i) {
    const auto& other = eps[(i + 7) % eps.size()];
    const auto r = movement_lead(eps[i].state, 14, kRightArm, kFps, other.gaze, {}, radius);
    if (!r.lead_frames) continue;
    abs_err += std::abs(double(*r.lead_frames - eps[i].lead));
    ++n;
  }
  ASSERT_GT(n, 0);
  EXPECT_GT(abs_err / n, 5.0);
}

TEST(Anticipation, DwellOngoingAtStartIsExcluded) {
  std::mt19937 rng(3);
  auto e = make_episode(rng, 100, 50, 60, {100, 100});  // dwell begins before frame 0
  const auto r = movement_lead(e.state, 14, kRightArm, kFps, e.gaze, {}, 20.0);
  EXPECT_FALSE(r.lead_frames.has_value());
  EXPECT_EQ(r.excluded_reason, "dwell ongoing at start");
}

TEST(Anticipation, DropoutsNeitherBreakNorExtendDwell) {
  std::vector<Vec2> g(20, Vec2{0, 0});
  for (int t = 10; t < 20; ++t) g[t] = {100, 100};
  std::vector<std::uint8_t> valid(20, 1);
  valid[14] = 0;
  g[14] = {500, 500};  // junk during the dropout
  EXPECT_EQ(dwell_start_containing(g, valid, 19, {100, 100}, 10.0), 10);
  EXPECT_EQ(dwell_start_containing(g, {}, 19, {100, 100}, 10.0), 15);
  EXPECT_EQ(dwell_start_containing(g, {}, 19, {0, 0}, 10.0), std::nullopt);
}

TEST(Anticipation, GripperEventsWithHysteresis) {
  // open (1) -> closing ramp -> closed (0) with noise -> opening -> open.
  std::vector<double> g;
  for (int t = 0; t < 10; ++t) g.push_back(1.0);
  for (int t = 0; t < 5; ++t) g.push_back(1.0 - 0.2 * (t + 1));   // 0.8 .. 0.0, crosses 0.4 at t=12
  for (int t = 0; t < 10; ++t) g.push_back(t % 2 ? 0.45 : 0.05);  // chatter inside the band
  for (int t = 0; t < 5; ++t) g.push_back(0.2 * (t + 1));         // crosses 0.6 at t=27
  const auto ev = gripper_events(g);
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].kind, GripperEvent::Kind::kGrasp);
  EXPECT_EQ(ev[0].frame, 12);
  EXPECT_EQ(ev[1].kind, GripperEvent::Kind::kRelease);
  EXPECT_EQ(ev[1].frame, 27);
  EXPECT_TRUE(gripper_events(std::vector<double>(30, 0.5)).empty());
}

TEST(Anticipation, FinalSustainedDwellOnset) {
  const Vec2 anchor{50, 50};
  std::vector<Vec2> g(60, Vec2{200, 200});
  for (int t = 5; t < 15; ++t) g[t] = anchor;   // an earlier long dwell
  for (int t = 20; t < 23; ++t) g[t] = anchor;  // too short (3 frames)
  for (int t = 30; t < 45; ++t) g[t] = anchor;  // the final one, spanning the event at 40
  for (int t = 50; t < 60; ++t) g[t] = anchor;  // after the event: ignored
  EXPECT_EQ(final_dwell_onset(g, {}, 40, anchor, 5.0, 5), 30);
  EXPECT_EQ(final_dwell_onset(g, {}, 25, anchor, 5.0, 5), 5);
  EXPECT_EQ(final_dwell_onset(g, {}, 25, anchor, 5.0, 3), 20);
  EXPECT_EQ(final_dwell_onset(g, {}, 3, anchor, 5.0, 5), std::nullopt);
}

TEST(Anticipation, LargestChangeCentroid) {
  ImageRGB8 a(40, 30), b(40, 30);
  auto set = [](ImageRGB8& im, int x, int y, std::uint8_t v) {
    for (int c = 0; c < 3; ++c) im.data[3 * (y * im.width + x) + c] = v;
  };
  for (int y = 10; y < 16; ++y)
    for (int x = 20; x < 24; ++x) set(b, x, y, 200);  // 4x6 block: centroid (22, 13)
  set(b, 2, 2, 255);                                  // a lone changed pixel elsewhere
  const auto c = largest_change_centroid(a, b);
  ASSERT_TRUE(c.has_value());
  EXPECT_DOUBLE_EQ(c->x, 22.0);
  EXPECT_DOUBLE_EQ(c->y, 13.0);
  EXPECT_FALSE(largest_change_centroid(a, a).has_value());
}

// An object (bright square at x 10..13, y 5..8) is present in every "before" frame and gone in
// every "after" frame; a dark bar (the arm) sweeps across both windows, a different column in
// each frame, and rests for one frame on a spot of its own. The anchor is the object, not the arm.
TEST(Anticipation, WindowChangeCentroidIgnoresTheMovingArm) {
  auto frame = [](bool object, int arm_x) {
    ImageRGB8 im(40, 30);
    std::fill(im.data.begin(), im.data.end(), std::uint8_t{120});
    for (int y = 0; y < 30; ++y) {
      for (int x = 0; x < 40; ++x) {
        std::uint8_t v = 120;
        if (object && x >= 10 && x < 14 && y >= 5 && y < 9) v = 250;
        if (x >= arm_x && x < arm_x + 5) v = 20;
        for (int c = 0; c < 3; ++c) im.data[3 * (y * 40 + x) + c] = v;
      }
    }
    return im;
  };
  std::vector<ImageRGB8> before, after;
  for (int k = 0; k < 8; ++k) before.push_back(frame(true, 5 * k));
  for (int k = 0; k < 8; ++k) after.push_back(frame(false, 35 - 5 * k));
  const auto c = window_change_centroid(before, after);
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR(c->x, 12.0, 0.01);
  EXPECT_NEAR(c->y, 7.0, 0.01);
  // Without the object there is no persistent change: the arm alone gives no anchor.
  std::vector<ImageRGB8> after_with_object;
  for (int k = 0; k < 8; ++k) after_with_object.push_back(frame(true, 35 - 5 * k));
  EXPECT_FALSE(window_change_centroid(before, after_with_object).has_value());
  EXPECT_FALSE(window_change_centroid({}, after).has_value());
}

// Two persistent changes: a large grey patch (an arm now resting there) and a small red one (an
// object put down). Blobs come largest first with their mean colours before and after, so a
// release can pick the red one by colour.
TEST(Anticipation, WindowChangeBlobsSizesAndColours) {
  auto make = [](bool changed) {
    ImageRGB8 f(32, 24);
    for (std::size_t i = 0; i < f.data.size(); i += 3) f.data[i] = f.data[i + 1] = f.data[i + 2] = 200;
    if (changed) {
      for (int y = 2; y < 12; ++y)
        for (int x = 2; x < 14; ++x) {
          auto* px = &f.data[3 * (static_cast<std::size_t>(y) * 32 + x)];
          px[0] = px[1] = px[2] = 70;
        }
      for (int y = 16; y < 20; ++y)
        for (int x = 24; x < 28; ++x) {
          auto* px = &f.data[3 * (static_cast<std::size_t>(y) * 32 + x)];
          px[0] = 205, px[1] = 40, px[2] = 40;
        }
    }
    return f;
  };
  const std::vector<ImageRGB8> before(6, make(false)), after(6, make(true));
  const auto blobs = window_change_blobs(before, after);
  ASSERT_EQ(blobs.size(), 2u);
  EXPECT_EQ(blobs[0].pixels, 120);
  EXPECT_EQ(blobs[1].pixels, 16);
  EXPECT_NEAR(blobs[0].centroid.x, 8.0, 1e-9);
  EXPECT_NEAR(blobs[0].centroid.y, 7.0, 1e-9);
  EXPECT_NEAR(blobs[1].centroid.x, 26.0, 1e-9);
  EXPECT_NEAR(blobs[1].centroid.y, 18.0, 1e-9);
  EXPECT_NEAR(blobs[1].before_rgb[0], 200.0, 1e-9);
  EXPECT_NEAR(blobs[1].after_rgb[0], 205.0, 1e-9);
  EXPECT_NEAR(blobs[1].after_rgb[1], 40.0, 1e-9);
  EXPECT_DOUBLE_EQ(colour_distance(blobs[1].after_rgb, {200.0, 45.0, 35.0}), 5.0);
  EXPECT_GT(colour_distance(blobs[0].after_rgb, {200.0, 45.0, 35.0}), 100.0);
  EXPECT_EQ(window_change_centroid(before, after)->x, blobs[0].centroid.x);
}

TEST(Anticipation, GripperEventPlacedAtItsLevelCrossing) {
  // A slow close: 1.0, 0.9, ... 0.0 from frame 5. The hysteresis fires below 0.45 (frame 11,
  // value 0.4); the event is placed where the signal crossed 0.5 (frame 11 reads 0.4 and frame
  // 10 reads 0.5, which is not below 0.5, so frame 11), and with event_level 0.55 at frame 10.
  std::vector<double> g(5, 1.0);
  for (int t = 0; t <= 10; ++t) g.push_back(1.0 - 0.1 * t);
  g.resize(30, 0.0);
  for (int t = 0; t <= 10; ++t) g.push_back(0.1 * t);
  g.resize(50, 1.0);
  auto ev = gripper_events(g);
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].frame, 11);
  EXPECT_EQ(ev[1].frame, 36);  // 0.6 at frame 36 is the first above 0.5
  GripperOptions o;
  o.event_level = 0.55;
  ev = gripper_events(g, o);
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].frame, 10);  // 0.5 < 0.55
  EXPECT_EQ(ev[1].frame, 36);  // 0.6 > 0.55
  o.event_level = 0.7;         // outside [closed_below, open_above]
  EXPECT_THROW(gripper_events(g, o), gp::UserError);
}

TEST(Anticipation, ChangeBlobDirectionAndOccupancy) {
  // Table (grey 150) with a red object at A that leaves (a departure) and a blue one that
  // arrives at B (an arrival); in the event frame a dark hand covers A.
  const int w = 40, h = 30;
  auto frame = [&](bool a_present, bool b_present, bool hand_on_a) {
    ImageRGB8 img(w, h);
    for (int i = 0; i < w * h; ++i) img.data[3 * i] = img.data[3 * i + 1] = img.data[3 * i + 2] = 150;
    auto fill = [&](int x0, int y0, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
      for (int y = y0; y < y0 + 5; ++y)
        for (int x = x0; x < x0 + 5; ++x) {
          img.data[3 * (y * w + x)] = r;
          img.data[3 * (y * w + x) + 1] = g;
          img.data[3 * (y * w + x) + 2] = b;
        }
    };
    if (a_present) fill(5, 5, 220, 30, 30);
    if (b_present) fill(25, 20, 30, 30, 220);
    if (hand_on_a) fill(5, 5, 20, 20, 20);
    return img;
  };
  std::vector<ImageRGB8> before(5, frame(true, false, false)), after(5, frame(false, true, false));
  const ImageRGB8 event = frame(true, false, true);
  const auto blobs = window_change_blobs(before, after, ChangeOptions{}, &event);
  ASSERT_EQ(blobs.size(), 2u);
  const ChangeBlob& a = blobs[0].centroid.x < 20 ? blobs[0] : blobs[1];
  const ChangeBlob& b = blobs[0].centroid.x < 20 ? blobs[1] : blobs[0];
  EXPECT_TRUE(a.departure());
  EXPECT_FALSE(b.departure());
  EXPECT_GT(a.ring, 0);
  EXPECT_NEAR(a.after_ring_rgb[0], 150.0, 1e-9);
  EXPECT_DOUBLE_EQ(a.event_differs_after, 1.0);   // the hand covers A at the event
  EXPECT_DOUBLE_EQ(b.event_differs_after, 1.0);   // B still empty at the event: differs from after
  EXPECT_DOUBLE_EQ(b.event_differs_before, 0.0);  // ... and looks like before
  const auto no_event = window_change_blobs(before, after);
  EXPECT_TRUE(std::isnan(no_event[0].event_differs_after));
}

TEST(Anticipation, SummaryMeanMedianAndExclusions) {
  std::vector<LeadSample> s = {
      {"T6", 0, LeadKind::kMovement, 50, 100.0, "", std::nullopt},
      {"T6", 1, LeadKind::kMovement, 50, 300.0, "", std::nullopt},
      {"T6", 2, LeadKind::kMovement, 50, 1100.0, "", std::nullopt},
      {"T6", 3, LeadKind::kMovement, 50, std::nullopt, "dwell ongoing at start", std::nullopt},
      {"T3", 0, LeadKind::kGrasp, 50, 200.0, "", std::nullopt}};
  const auto out = summarize_leads(s);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].n, 3);
  EXPECT_EQ(out[0].excluded, 1);
  EXPECT_DOUBLE_EQ(out[0].mean_ms, 500.0);
  EXPECT_DOUBLE_EQ(out[0].median_ms, 300.0);
  EXPECT_EQ(out[1].task, "T3");
  EXPECT_STREQ(lead_kind_name(out[1].kind), "grasp");
}

TEST(Anticipation, TruthScoreCountsEveryPlantedEvent) {
  // Episode 0 plants a movement lead (10 frames at onset 40), a right grasp (lead 15 at 100)
  // and a left release (lead 6 at 150); the measurement gets the movement right, the grasp 2
  // frames short at frame 99, misses the release (excluded) and has an extra grasp that no
  // planted event wants.
  const auto path =
      std::filesystem::temp_directory_path() / ("gp_truth_" + std::to_string(::getpid()) + ".json");
  {
    std::ofstream f(path);
    f << R"({"episodes": [{"episode_index": 0, "fps": 15,
      "movement_onset": {"frame": 40, "planted_lead_s": 0.6667, "anchor_px": null},
      "events": [{"type": "grasp", "arm": "right", "frame": 100, "planted_lead_s": 1.0, "anchor_px": [10, 10]},
                 {"type": "release", "arm": "left", "frame": 150, "planted_lead_s": 0.4, "anchor_px": [50, 50]},
                 {"type": "grasp", "arm": "left", "frame": 170, "planted_lead_s": null, "anchor_px": [0, 0]}]}]})";
  }
  const double fr = 1000.0 / 15.0;
  std::vector<LeadSample> m = {
      {"t", 0, LeadKind::kMovement, 40, 10 * fr, "", std::nullopt, -1},
      {"t", 0, LeadKind::kGrasp, 99, 13 * fr, "", Vec2{13, 14}, 6},
      {"t", 0, LeadKind::kGrasp, 101, 15 * fr, "", Vec2{10, 10}, 13},  // wrong arm
      {"t", 0, LeadKind::kRelease, 151, std::nullopt, "no sustained dwell", Vec2{50, 50}, 13}};
  const TruthScore s = score_against_truth(m, path);
  ASSERT_EQ(s.events.size(), 3u);
  ASSERT_EQ(s.kinds.size(), 3u);
  EXPECT_EQ(s.kinds[0].kind, LeadKind::kMovement);
  EXPECT_NEAR(s.kinds[0].mean_abs_error_frames, 0.0, 0.01);
  EXPECT_EQ(s.kinds[1].measured, 1);
  EXPECT_NEAR(s.kinds[1].mean_abs_error_frames, 2.0, 1e-9);
  EXPECT_NEAR(s.kinds[1].anchor_median_px, 5.0, 1e-9);
  EXPECT_EQ(s.kinds[2].planted, 1);
  EXPECT_EQ(s.kinds[2].measured, 0);
  EXPECT_DOUBLE_EQ(s.kinds[2].measured_fraction, 0.0);
  EXPECT_TRUE(std::isnan(s.kinds[2].mean_abs_error_frames));
  EXPECT_NEAR(s.kinds[2].mean_abs_error_all_frames, 6.0, 1e-9);  // the miss counts its whole lead
  EXPECT_EQ(s.events[2].miss_reason, "no sustained dwell");
  // With a 0-frame match window the 1-frame-early grasp is a miss too.
  const TruthScore strict = score_against_truth(m, path, TruthScoreOptions{.match_frames = 0});
  EXPECT_EQ(strict.kinds[1].measured, 0);
  EXPECT_EQ(strict.events[1].miss_reason, "no event detected");
  {
    std::ofstream f(path);
    f << R"({"episodes": [{"episode_index": 0, "movement_onset": {}, "events": []}]})";
  }
  try {
    score_against_truth(m, path);
    ADD_FAILURE() << "a truth episode without fps was accepted";
  } catch (const gp::UserError& e) {
    EXPECT_NE(std::string(e.what()).find("episodes[0]: missing field 'fps'"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace gp::analysis
