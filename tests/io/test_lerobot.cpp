#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "io/lerobot.h"
#include "test_util.h"

namespace gp::io {
namespace {
using namespace gp::io::testing;
namespace fs = std::filesystem;

TEST(LeRobot, RoundTripColumnsAndFrames) {
  const fs::path dir = temp_dir("roundtrip");
  const fs::path root = dir / "ds";
  write_small(root, 3, 2);
  auto ds = LeRobotDataset::open(root);
  EXPECT_EQ(ds.codebase_version(), "v3.0");
  EXPECT_EQ(ds.fps(), 10);
  EXPECT_EQ(ds.num_episodes(), 3);
  EXPECT_EQ(ds.total_frames(), 5 + 6 + 7);
  ASSERT_EQ(ds.tasks().size(), 2u);
  EXPECT_EQ(ds.tasks()[0], "stack red bowls");
  ASSERT_EQ(ds.cameras().size(), 2u);
  EXPECT_EQ(ds.cameras()[0].width, 64);
  EXPECT_EQ(ds.cameras()[0].height, 64);
  EXPECT_EQ(ds.cameras()[0].codec, "av1");
  for (int ep = 0; ep < 3; ++ep) {
    const auto& meta = ds.episode(ep);
    EXPECT_EQ(meta.length, 5 + ep);
    EXPECT_EQ(meta.tasks.at(0), ep % 2 ? "stack yellow bowls" : "stack red bowls");
    auto cols = ds.read_columns(ep);
    const Column& st = cols.at("observation.state");
    ASSERT_EQ(st.dim, 4);
    for (int t = 0; t < meta.length; ++t) {
      for (int k = 0; k < 4; ++k) EXPECT_FLOAT_EQ(st.at(t, k), static_cast<float>(state_value(ep, t, k)));
      EXPECT_EQ(cols.at("frame_index").at(t), t);
      EXPECT_EQ(cols.at("index").at(t), meta.dataset_from_index + t);
      EXPECT_EQ(cols.at("episode_index").at(t), ep);
      EXPECT_EQ(cols.at("task_index").at(t), ep % 2);
      EXPECT_FLOAT_EQ(cols.at("timestamp").at(t), static_cast<float>(t / 10.0));
      EXPECT_FLOAT_EQ(cols.at("observation.gaze").at(t, 0), 10.5f + t);
      EXPECT_EQ(cols.at("observation.gaze_valid").at(t), t % 3 == 2 ? 0.0 : 1.0);
    }
    for (int c = 0; c < 2; ++c) {
      auto reader = ds.open_video(ep, ds.cameras()[c].key);
      ImageRGB8 img;
      int t = 0;
      while (reader->next(img)) {
        EXPECT_LT(mean_abs_diff(img, test_image(64, 64, t, c)), 6.0) << "ep " << ep << " frame " << t;
        ++t;
      }
      EXPECT_EQ(t, meta.length);
    }
    ImageRGB8 f = ds.read_frame(ep, ds.cameras()[1].key, 3);
    EXPECT_LT(mean_abs_diff(f, test_image(64, 64, 3, 1)), 6.0);
  }
  EXPECT_THROW(ds.read_column(0, "nope"), UserError);
  EXPECT_THROW(ds.episode(7), UserError);
  EXPECT_THROW(ds.read_frame(0, ds.cameras()[0].key, 5), UserError);
  fs::remove_all(dir);
}

TEST(LeRobot, H264RoundTrip) {
  const fs::path dir = temp_dir("h264");
  write_small(dir / "ds", 2, 1, VideoCodec::kH264);
  auto ds = LeRobotDataset::open(dir / "ds");
  EXPECT_EQ(ds.cameras()[0].codec, "h264");
  auto r = ds.open_video(1, ds.cameras()[0].key);
  ImageRGB8 img;
  int t = 0;
  while (r->next(img)) EXPECT_LT(mean_abs_diff(img, test_image(64, 64, t++, 0)), 6.0);
  EXPECT_EQ(t, 6);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace gp::io
