#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "core/error.h"
#include "io/lerobot.h"
#include "prompt/calibration.h"
#include "prompt/raw_recording.h"
#include "prompt/register.h"
#include "test_support.h"

namespace gp::prompt {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;
using testing::temporaries_of;
using testing::write_tiny_dataset;

TEST(Calibration, JsonRoundTripAndFieldErrors) {
  TempDir tmp;
  const Calibration c = sim_calibration(64);
  save_calibration(c, tmp.path / "c.json");
  const Calibration back = load_calibration(tmp.path / "c.json");
  EXPECT_EQ(calibration_to_json(back), calibration_to_json(c));

  nlohmann::json j = calibration_to_json(c);
  j["fisheye"]["model"] = "pinhole";
  try {
    calibration_from_json(j, "x.json");
    FAIL();
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("x.json: field 'fisheye.model'"), std::string::npos) << e.what();
  }
  j = calibration_to_json(c);
  j["crop"]["widht"] = 3;
  EXPECT_THROW(calibration_from_json(j, "x.json"), UserError);  // unknown key
  j = calibration_to_json(c);
  j["crop"]["width"] = 100000;
  EXPECT_THROW(calibration_from_json(j, "x.json"), UserError);
}

// Sim dataset -> raw recording (fisheye head video + gaze rays by the forward chain) ->
// register: the registered gaze (no filtering) equals the simulator's unfiltered gaze.
TEST(Register, RawFromSimRegistersBackToTheTruth) {
  TempDir tmp;
  const auto truth = write_tiny_dataset(tmp.path / "sim", 2, 14, 64, 3);
  const auto sim = io::LeRobotDataset::open(tmp.path / "sim");
  const Calibration calib = sim_calibration(64);
  const RawWriteSummary ws = write_raw_recording(sim, calib, tmp.path / "raw");
  EXPECT_EQ(ws.frames, 28);
  EXPECT_EQ(ws.gaze_source, "observation.gaze_raw");
  EXPECT_EQ(ws.invalid_gaze, 4);  // frames 3 and 10 of each episode
  EXPECT_TRUE(fs::exists(tmp.path / "raw/episode_000001/head.mp4"));
  EXPECT_TRUE(fs::exists(tmp.path / "raw/episode_000000/cam_left_wrist.mp4"));
  EXPECT_EQ(temporaries_of(tmp.path / "raw"), 0);

  RegisterOptions ro;
  ro.recording = tmp.path / "raw";
  ro.out = tmp.path / "reg";
  ro.filter = TraceFilter::kNone;
  ro.video.codec = io::VideoCodec::kH264;
  const RegisterSummary rs = register_recording(ro);
  EXPECT_EQ(rs.frames, 28);
  EXPECT_EQ(rs.registered, 24);
  EXPECT_EQ(rs.failures.at("invalid_sample"), 4);

  const auto reg = io::LeRobotDataset::open(tmp.path / "reg");
  ASSERT_EQ(reg.num_episodes(), 2);
  EXPECT_EQ(reg.episode(1).tasks.front(), "stack the cubes");
  double worst = 0.0;
  for (int e = 0; e < 2; ++e) {
    const auto g = reg.read_column(e, "observation.gaze");
    const auto v = reg.read_column(e, "observation.gaze_valid");
    const auto s = reg.read_column(e, "observation.state");
    for (int i = 0; i < 14; ++i) {
      EXPECT_EQ(v.at(i) != 0.0, static_cast<bool>(truth[e].gaze_valid[i])) << e << " " << i;
      EXPECT_TRUE(std::isfinite(g.at(i, 0)) && std::isfinite(g.at(i, 1)));
      EXPECT_NEAR(s.at(i, 0), 0.1 * i, 1e-6);
      if (!truth[e].gaze_valid[i]) continue;
      worst = std::max(worst,
                       std::hypot(g.at(i, 0) - truth[e].gaze_raw[i].x, g.at(i, 1) - truth[e].gaze_raw[i].y));
    }
  }
  EXPECT_LT(worst, 0.5);   // the bound
  EXPECT_LT(worst, 1e-3);  // in fact exact up to float32 storage

  // The head view survives raw rendering + cropping (lossy video twice, no geometry change).
  ImageRGB8 a = sim.read_frame(0, "observation.images.cam_high", 5);
  ImageRGB8 b = reg.read_frame(0, "observation.images.cam_high", 5);
  ASSERT_EQ(a.width, b.width);
  double diff = 0;
  for (std::size_t k = 0; k < a.data.size(); ++k) diff += std::abs(int(a.data[k]) - int(b.data[k]));
  EXPECT_LT(diff / a.data.size(), 6.0);
}

TEST(Register, FilteredTraceIsFiniteAndMarksGaps) {
  TempDir tmp;
  const auto truth = write_tiny_dataset(tmp.path / "sim", 1, 20, 64, 5);
  write_raw_recording(io::LeRobotDataset::open(tmp.path / "sim"), sim_calibration(64), tmp.path / "raw");
  RegisterOptions ro;
  ro.recording = tmp.path / "raw";
  ro.out = tmp.path / "reg";
  ro.filter = TraceFilter::kRts;
  ro.video.codec = io::VideoCodec::kH264;
  register_recording(ro);
  const auto reg = io::LeRobotDataset::open(tmp.path / "reg");
  const auto g = reg.read_column(0, "observation.gaze");
  const auto v = reg.read_column(0, "observation.gaze_valid");
  double err = 0;
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(v.at(i) != 0.0, static_cast<bool>(truth[0].gaze_valid[i]));
    ASSERT_TRUE(std::isfinite(g.at(i, 0)) && std::isfinite(g.at(i, 1)));
    err = std::max(err, std::hypot(g.at(i, 0) - truth[0].gaze_raw[i].x, g.at(i, 1) - truth[0].gaze_raw[i].y));
  }
  EXPECT_LT(err, 64.0 / 8);  // smoothed straight-line motion stays near the truth, gaps included
  EXPECT_TRUE(fs::exists(tmp.path / "reg/meta/gazeprompt_registration.json"));
}

TEST(Register, BadInputNamesTheFileAndLeavesNothing) {
  TempDir tmp;
  write_tiny_dataset(tmp.path / "sim", 1, 4, 64, 9);
  write_raw_recording(io::LeRobotDataset::open(tmp.path / "sim"), sim_calibration(64), tmp.path / "raw");
  // A calibration whose raw frame size does not match the head video.
  Calibration wrong = sim_calibration(32);
  save_calibration(wrong, tmp.path / "wrong.json");
  RegisterOptions ro;
  ro.recording = tmp.path / "raw";
  ro.calibration = tmp.path / "wrong.json";
  ro.out = tmp.path / "reg";
  ro.video.codec = io::VideoCodec::kH264;
  try {
    register_recording(ro);
    FAIL();
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("head.mp4"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(tmp.path / "reg"));
  // A corrupt gaze line.
  {
    std::ofstream g(tmp.path / "raw/episode_000000/gaze.jsonl", std::ios::app);
    g << "{\"frame\": 4, \"t\": 0.3, \"valid\": \"yes\"}\n";
  }
  ro.calibration.clear();
  try {
    register_recording(ro);
    FAIL();
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("gaze.jsonl:5: field 'valid'"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(tmp.path / "reg"));
}

}  // namespace
}  // namespace gp::prompt
