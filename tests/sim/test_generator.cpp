#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "core/blob.h"
#include "sim/episode.h"
#include "sim/robot.h"
#include "sim/world.h"

namespace gp::sim {
namespace {

std::uint64_t hash_bytes(const std::vector<std::uint8_t>& v) {
  std::uint64_t h = 1469598103934665603ULL;
  for (std::uint8_t b : v) h = (h ^ b) * 1099511628211ULL;
  return h;
}

double max_arm_speed(const EpisodeData& d, int i, int arm) {
  double m = 0.0;
  for (int j = 0; j < 6; ++j)
    m = std::max(m, std::abs(d.state[i][arm * 7 + j] - d.state[i - 1][arm * 7 + j]) * d.fps);
  return m;
}

// The paper's dwell measurement (app:anticipation): onset of the final continuous run of frames,
// ending at `event_frame`, whose gaze lies within `radius` of `anchor`; -1 when no run of
// at least `min_frames` ends there.
double measured_lead(const EpisodeData& d, int event_frame, Vec2 anchor, double radius, int min_frames) {
  int start = event_frame;
  auto inside = [&](int i) { return std::hypot(d.gaze[i].x - anchor.x, d.gaze[i].y - anchor.y) <= radius; };
  if (event_frame >= d.length || !inside(event_frame)) return -1.0;
  while (start > 0 && inside(start - 1)) --start;
  if (event_frame - start + 1 < min_frames) return -1.0;
  return static_cast<double>(event_frame - start) / d.fps;
}

TEST(SimGenerator, SameSeedSameEpisodeDifferentSeedDifferent) {
  for (TaskId task : all_tasks()) {
    EpisodeGenerator a(task, 42), b(task, 42), c(task, 43);
    const EpisodeData &da = a.data(), &db = b.data(), &dc = c.data();
    ASSERT_EQ(da.length, db.length) << task_key(task);
    EXPECT_EQ(da.truth.dump(), db.truth.dump());
    EXPECT_EQ(da.state, db.state);
    for (int i = 0; i < da.length; ++i) {
      ASSERT_EQ(da.gaze[i].x, db.gaze[i].x);
      ASSERT_EQ(da.gaze[i].y, db.gaze[i].y);
    }
    EXPECT_NE(da.truth.dump(), dc.truth.dump());
    FrameImages fa, fb;
    const int mid = da.length / 2;
    a.render(mid, fa);
    b.render(mid, fb);
    EXPECT_EQ(hash_bytes(fa.head.data), hash_bytes(fb.head.data));
    EXPECT_EQ(hash_bytes(fa.left_wrist.data), hash_bytes(fb.left_wrist.data));
  }
}

TEST(SimGenerator, EpisodeLengthsFollowThePaperOrdering) {
  std::map<TaskId, double> mean_s;
  const int n = 4;
  for (TaskId task : all_tasks()) {
    double sum = 0.0;
    for (int k = 0; k < n; ++k) sum += EpisodeGenerator(task, episode_seed(7, task, k)).data().length / 15.0;
    mean_s[task] = sum / n;
  }
  const double short_max = std::max(mean_s[TaskId::kT5], mean_s[TaskId::kT6]);
  const double long_min = std::min(mean_s[TaskId::kT3], mean_s[TaskId::kT4]);
  EXPECT_GT(long_min, 3.0 * short_max);
  for (TaskId mid : {TaskId::kT1, TaskId::kT2}) {
    EXPECT_GT(mean_s[mid], short_max * 1.3) << task_key(mid);
    EXPECT_LT(mean_s[mid], long_min * 0.7) << task_key(mid);
  }
  // Paper means: 13.0, 12.9, 35.2, 39.6, 7.5, 7.3 s.
  const std::map<TaskId, double> paper = {{TaskId::kT1, 13.0}, {TaskId::kT2, 12.9}, {TaskId::kT3, 35.2},
                                          {TaskId::kT4, 39.6}, {TaskId::kT5, 7.5},  {TaskId::kT6, 7.3}};
  for (auto [task, p] : paper) {
    EXPECT_GT(mean_s[task], 0.6 * p) << task_key(task);
    EXPECT_LT(mean_s[task], 1.5 * p) << task_key(task);
  }
}

TEST(SimGenerator, JointSpeedsRestBelowAndMoveAboveThreshold) {
  for (TaskId task : all_tasks()) {
    const EpisodeData d = EpisodeGenerator(task, 11).data();
    int first_move = d.length;
    for (int arm = 0; arm < 2; ++arm) {
      const int on = detect_movement_onset(d.state, d.fps, 0.5, arm);
      if (on >= 0) first_move = std::min(first_move, on);
    }
    ASSERT_LT(first_move, d.length) << task_key(task);
    ASSERT_GE(first_move, 3) << task_key(task) << ": the operator starts at rest";
    // At rest = before the operator's command starts to move (beyond its tremor, < 0.1 rad/s).
    int first_command = 1;
    auto command_speed = [&](int i) {
      double m = 0.0;
      for (int j = 0; j < 14; ++j)
        if (j % 7 != 6) m = std::max(m, std::abs(d.action[i][j] - d.action[i - 1][j]) * d.fps);
      return m;
    };
    while (first_command < d.length && command_speed(first_command) < 0.1) ++first_command;
    ASSERT_LE(first_command, first_move) << task_key(task);
    double rest_max = 0.0, move_max = 0.0;
    for (int i = 1; i < first_command; ++i)
      for (int arm = 0; arm < 2; ++arm) rest_max = std::max(rest_max, max_arm_speed(d, i, arm));
    for (int i = 1; i < d.length; ++i)
      for (int arm = 0; arm < 2; ++arm) move_max = std::max(move_max, max_arm_speed(d, i, arm));
    EXPECT_LT(rest_max, 0.25) << task_key(task);
    EXPECT_GT(move_max, 1.0) << task_key(task);
    // A demonstration ends World::kSettleS after the task is done (the arms may still be on their
    // way back to rest): the last release is that long before the end.
    EXPECT_TRUE(d.success) << task_key(task);
    double last_release = -1.0;
    for (const auto& e : d.truth["events"])
      if (e["type"] == "release") last_release = std::max(last_release, e["time_s"].get<double>());
    EXPECT_NEAR(d.length / 15.0 - last_release, World::kSettleS, 0.25) << task_key(task);
  }
}

TEST(SimGenerator, GazeIsFiniteWithBlinksAndTracksTheEye) {
  int invalid_runs = 0;
  for (TaskId task : all_tasks()) {
    for (int k = 0; k < 2; ++k) {
      const EpisodeData d = EpisodeGenerator(task, episode_seed(5, task, k)).data();
      int valid = 0;
      std::vector<double> err;
      for (int i = 0; i < d.length; ++i) {
        ASSERT_TRUE(std::isfinite(d.gaze[i].x) && std::isfinite(d.gaze[i].y))
            << task_key(task) << " frame " << i;
        valid += d.gaze_valid[i];
        if (i > 0 && !d.gaze_valid[i] && d.gaze_valid[i - 1]) ++invalid_runs;
        err.push_back(std::hypot(d.gaze[i].x - d.gaze_true[i].x, d.gaze[i].y - d.gaze_true[i].y));
      }
      const double frac = static_cast<double>(valid) / d.length;
      EXPECT_GT(frac, 0.80) << task_key(task);
      EXPECT_LT(frac, 0.999) << task_key(task);
      std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
      EXPECT_LT(err[err.size() / 2], 0.02 * 224) << task_key(task) << ": filtered gaze follows the eye";
      // The truth records null exactly where the tracker had no sample.
      for (int i = 0; i < d.length; ++i) EXPECT_EQ(d.truth["gaze_raw"][i].is_null(), !d.gaze_valid[i]);
    }
  }
  EXPECT_GT(invalid_runs, 6);
}

TEST(SimGenerator, PlantedLeadsMatchThePapersMeasurement) {
  const double r150 = 150.0 / 2160.0 * 224, r200 = 200.0 / 2160.0 * 224;
  std::vector<double> grasp_err, release_err, grasp_leads, release_leads, onset_err, onset_leads;
  for (int k = 0; k < 3; ++k) {
    const EpisodeData d = EpisodeGenerator(TaskId::kT3, episode_seed(9, TaskId::kT3, k)).data();
    for (const auto& e : d.truth["events"]) {
      if (e["planted_lead_s"].is_null()) continue;
      const Vec2 anchor{e["anchor_px"][0].get<double>(), e["anchor_px"][1].get<double>()};
      const double m = measured_lead(d, e["frame"].get<int>(), anchor, r150, 5);
      const double planted = e["planted_lead_s"].get<double>();
      (e["type"] == "grasp" ? grasp_err : release_err).push_back(m - planted);
      (e["type"] == "grasp" ? grasp_leads : release_leads).push_back(m);
    }
  }
  for (int k = 0; k < 6; ++k) {
    const EpisodeData d = EpisodeGenerator(TaskId::kT6, episode_seed(9, TaskId::kT6, k)).data();
    const auto& mo = d.truth["movement_onset"];
    ASSERT_FALSE(mo["frame"].is_null());
    const int f = mo["frame"].get<int>();
    const double m = measured_lead(d, f, d.gaze[f], r200, 5);
    onset_err.push_back(m - mo["planted_lead_s"].get<double>());
    onset_leads.push_back(m);
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  auto abs_median = [&](std::vector<double> v) {
    for (double& x : v) x = std::abs(x);
    return median(v);
  };
  ASSERT_GT(grasp_err.size(), 12u);
  // Measured on the filtered trace, a dwell starts up to ~2 frames (0.13 s at 15 fps) after the
  // eyes land: the saccade's last frame plus the Kalman filter settling.
  EXPECT_LT(abs_median(grasp_err), 0.2);
  EXPECT_LT(abs_median(release_err), 0.2);
  EXPECT_LT(abs_median(onset_err), 0.2);
  EXPECT_GT(median(grasp_err), -0.2);
  EXPECT_LT(median(grasp_err), 0.05);
  EXPECT_NEAR(median(grasp_leads), 1.7, 0.35);
  EXPECT_NEAR(median(release_leads), 0.9, 0.25);
  EXPECT_NEAR(median(onset_leads), 0.95, 0.3);
}

TEST(SimGenerator, T1GazeFollowsTheInstructedColourBeforeTheFirstGrasp) {
  for (int k = 0; k < 6; ++k) {
    const EpisodeData d = EpisodeGenerator(TaskId::kT1, episode_seed(3, TaskId::kT1, k)).data();
    const std::string colour = d.instruction == "stack red bowls" ? "red" : "yellow";
    int first_grasp = d.length;
    for (const auto& e : d.truth["events"])
      if (e["type"] == "grasp") first_grasp = std::min(first_grasp, e["frame"].get<int>());
    int on_colour = 0;
    for (int i = 0; i < first_grasp; ++i) {
      std::string nearest;
      double best = 1e9;
      for (const auto& [name, p] : d.truth["placements_px"].items()) {
        const double dist =
            std::hypot(d.gaze_true[i].x - p[0].get<double>(), d.gaze_true[i].y - p[1].get<double>());
        if (dist < best) {
          best = dist;
          nearest = name;
        }
      }
      on_colour += nearest.rfind(colour, 0) == 0;
    }
    EXPECT_GT(on_colour, 0.9 * first_grasp) << d.instruction;
  }
}

TEST(SimGenerator, GazeRestsOnVisibleObjectsAndTheBallIsBlobDetectable) {
  const Rgb table{176, 178, 170};
  for (TaskId task : all_tasks()) {
    EpisodeGenerator gen(task, 21);
    const EpisodeData& d = gen.data();
    FrameImages im;
    int on_object = 0, n = 0;
    for (int i = 0; i < d.length; i += 7, ++n) {
      gen.render(i, im);
      const int cx = static_cast<int>(d.gaze_true[i].x), cy = static_cast<int>(d.gaze_true[i].y);
      bool hit = false;
      for (int y = cy - 3; y <= cy + 3; ++y)
        for (int x = cx - 3; x <= cx + 3; ++x) {
          if (x < 0 || y < 0 || x >= im.head.width || y >= im.head.height) continue;
          const std::uint8_t* p = im.head.view().pixel(x, y);
          hit = hit || std::abs(p[0] - table.r) + std::abs(p[1] - table.g) + std::abs(p[2] - table.b) > 30;
        }
      on_object += hit;
    }
    // t6 looks ahead at the (still empty) interception point before the ball arrives.
    EXPECT_GT(on_object, (task == TaskId::kT6 ? 0.7 : 0.85) * n) << task_key(task);
  }
  EpisodeGenerator gen(TaskId::kT6, 4);
  FrameImages im;
  const int f = static_cast<int>(gen.data().truth["params"]["ball_release_s"].get<double>() * 15) + 5;
  gen.render(f, im);
  BlobDetector det;
  const auto blob = det.detect(im.head.view());
  ASSERT_TRUE(blob.has_value());
  EXPECT_GT(blob->area, 40);
}

TEST(SimGenerator, RenderedArmFollowsTheState) {
  EpisodeGenerator gen(TaskId::kT5, 8);
  const EpisodeData& d = gen.data();
  for (int i = 0; i < d.length; i += 10) {
    for (int arm = 0; arm < 2; ++arm) {
      const ArmPose pose = forward_kinematics(arm_geometry(arm), joints_from_state(d.state[i], arm));
      const ArmJoints back = inverse_kinematics(arm_geometry(arm), pose.tip, pose.yaw, pose.gripper);
      const ArmPose again = forward_kinematics(arm_geometry(arm), back);
      EXPECT_NEAR(again.tip.x, pose.tip.x, 1e-6);
      EXPECT_NEAR(again.tip.y, pose.tip.y, 1e-6);
      EXPECT_NEAR(again.tip.z, pose.tip.z, 1e-6);
    }
  }
  EXPECT_EQ(joint_names().size(), 14u);
  EXPECT_EQ(joint_names()[0], "right_waist");
  EXPECT_EQ(joint_names()[13], "left_gripper");
}

}  // namespace
}  // namespace gp::sim
