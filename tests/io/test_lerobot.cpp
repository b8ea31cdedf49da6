#include <gtest/gtest.h>
#include <sched.h>

#include <cmath>
#include <fstream>
#include <memory>
#include <thread>

#include "core/error.h"
#include "io/lerobot.h"
#include "test_util.h"

namespace gp::io {
namespace {
using namespace gp::io::testing;
namespace fs = std::filesystem;

class RoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(RoundTrip, ColumnsFramesAndStats) {
  const std::string version = GetParam();
  const fs::path dir = temp_dir("roundtrip" + version);
  const fs::path root = dir / "ds";
  write_small(root, 3, 2, VideoCodec::kAv1, version);
  auto ds = LeRobotDataset::open(root);
  EXPECT_EQ(ds.codebase_version(), version);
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
    // Stored per-episode stats: exact for numeric features, [3,1,1] for cameras.
    const auto& stats = ds.episode_stats(ep);
    ASSERT_TRUE(stats.contains("observation.state")) << stats.dump();
    EXPECT_NEAR(stats["observation.state"]["min"][0].get<double>(), static_cast<float>(state_value(ep, 0, 0)),
                1e-6);
    EXPECT_NEAR(stats["observation.state"]["max"][0].get<double>(),
                static_cast<float>(state_value(ep, 4 + ep, 0)), 1e-6);
    EXPECT_EQ(stats["observation.state"]["count"][0].get<int>(), 5 + ep);
    EXPECT_EQ(stats["observation.gaze_valid"]["min"][0], false);
    EXPECT_EQ(stats[ds.cameras()[0].key]["mean"].size(), 3u);
    EXPECT_EQ(stats.contains("frame_index"), true);
    EXPECT_EQ(stats["observation.state"].contains("q01"), version == "v3.0");
    const auto loc = ds.video_location(ep, ds.cameras()[0].key);
    EXPECT_TRUE(fs::is_regular_file(loc.file)) << loc.file;
    if (version == "v2.1") {
      char name[64];
      std::snprintf(name, sizeof name, "episode_%06d.mp4", ep);
      EXPECT_EQ(loc.file, root / "videos/chunk-000" / ds.cameras()[0].key / name);
      EXPECT_EQ(loc.from_s, 0.0);
    }
  }
  if (version == "v2.1") {
    for (const char* f : {"meta/episodes.jsonl", "meta/tasks.jsonl", "meta/episodes_stats.jsonl",
                          "data/chunk-000/episode_000000.parquet", "data/chunk-000/episode_000002.parquet"}) {
      EXPECT_TRUE(fs::is_regular_file(root / f)) << f;
    }
    EXPECT_FALSE(fs::exists(root / "meta/stats.json"));
    EXPECT_EQ(ds.info()["total_videos"], 6);
    EXPECT_EQ(ds.info()["total_chunks"], 1);
  }
  EXPECT_THROW(ds.read_column(0, "nope"), UserError);
  EXPECT_THROW(ds.episode(7), UserError);
  EXPECT_THROW(ds.read_frame(0, ds.cameras()[0].key, 5), UserError);
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Versions, RoundTrip, ::testing::Values("v3.0", "v2.1"), [](const auto& param_info) {
  return param_info.param == "v3.0" ? std::string("v30") : std::string("v21");
});

// A 64x48 camera whose info.json gives only `shape` and `names` (no video info block), once in
// LeRobot's HWC order and once in the CHW order of openpi's converters.
TEST(LeRobot, CameraSizeFollowsTheAxisNamesOfTheShape) {
  const fs::path dir = temp_dir("chw");
  write_small(dir / "ds", 1, 1, VideoCodec::kAv1, "v3.0", 64, 48);
  const fs::path info_path = dir / "ds/meta/info.json";
  const auto original = nlohmann::ordered_json::parse(std::ifstream(info_path));
  const std::vector<std::pair<nlohmann::json, nlohmann::json>> layouts = {
      {{48, 64, 3}, {"height", "width", "channels"}}, {{3, 48, 64}, {"channels", "height", "width"}}};
  for (const auto& [shape, names] : layouts) {
    auto info = original;
    auto& cam = info["features"]["observation.images.cam_high"];
    cam.erase("info");
    cam.erase("video_info");
    cam["shape"] = shape;
    cam["names"] = names;
    std::ofstream(info_path, std::ios::trunc) << info.dump(4);
    const auto ds = LeRobotDataset::open(dir / "ds");
    ASSERT_EQ(ds.cameras().size(), 1u);
    EXPECT_EQ(ds.cameras()[0].width, 64) << names.dump();
    EXPECT_EQ(ds.cameras()[0].height, 48) << names.dump();
    const ImageRGB8 frame = ds.read_frame(0, "observation.images.cam_high", 2);
    EXPECT_EQ(frame.width, 64);
    EXPECT_EQ(frame.height, 48);
    EXPECT_LT(mean_abs_diff(frame, test_image(64, 48, 2, 0)), 6.0) << names.dump();
  }
  fs::remove_all(dir);
}

// One LeRobotDataset read from four threads at once gives what a single thread reads.
TEST(LeRobot, ConcurrentReadsOfOneDatasetAgreeWithASerialRead) {
  const fs::path dir = temp_dir("concurrent");
  write_small(dir / "ds", 4, 2);
  const auto ds = LeRobotDataset::open(dir / "ds");
  struct Read {
    std::vector<std::vector<double>> state;
    std::vector<std::vector<std::uint8_t>> frames;
  };
  auto read_all = [&ds] {
    Read r;
    for (std::int64_t e = 0; e < ds.num_episodes(); ++e) {
      r.state.push_back(ds.read_column(e, "observation.state").values);
      for (const auto& cam : ds.cameras()) {
        auto v = ds.open_video(e, cam.key);
        ImageRGB8 img;
        while (v->next(img)) r.frames.push_back(img.data);
        r.frames.push_back(ds.read_frame(e, cam.key, 3).data);
      }
    }
    return r;
  };
  const Read serial = read_all();
  ASSERT_EQ(serial.state.size(), 4u);
  std::vector<Read> parallel(4);
  {
    std::vector<std::thread> threads;
    for (auto& p : parallel)
      threads.emplace_back([&p, &read_all] {
        for (int k = 0; k < 3; ++k) p = read_all();
      });
    for (auto& t : threads) t.join();
  }
  for (const auto& p : parallel) {
    EXPECT_EQ(p.state, serial.state);
    EXPECT_EQ(p.frames, serial.frames);
  }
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

namespace gp::io {
namespace {
TEST(Video, SmallFramesFallBackToLibaomAndDecodeWindow) {
  const auto dir = testing::temp_dir("video_small");
  {
    VideoEncoder enc(dir / "s.mp4", 48, 32, 10);
    EXPECT_EQ(enc.encoder_name(), "libaom-av1");
    for (int t = 0; t < 6; ++t) enc.add_frame(testing::test_image(48, 32, t, 0).view());
    enc.finish();
  }
  const VideoProbe p = probe_video(dir / "s.mp4");
  EXPECT_EQ(p.codec, "av1");
  EXPECT_EQ(p.width, 48);
  EXPECT_NEAR(p.duration_s, 0.6, 1e-6);
  VideoDecoder dec(dir / "s.mp4", 0.2, 0.5);  // frames 2, 3, 4
  ImageRGB8 img;
  std::vector<double> pts;
  while (dec.next(img)) pts.push_back(dec.pts_s());
  ASSERT_EQ(pts.size(), 3u);
  EXPECT_NEAR(pts[0], 0.2, 1e-6);
  EXPECT_NEAR(pts[2], 0.4, 1e-6);
  std::filesystem::remove_all(dir);
}

// libsvtav1 switches the thread that opens an encoder to SCHED_FIFO 99 where it may (as root, as
// in CI). That stays while any encoder opened on the thread lives (SVT-AV1 hung when it was
// changed mid-encode) and is undone when the last one is freed, so that threads started later,
// such as torch's pool, are not real-time. As non-root nothing changes and this checks little.
TEST(Video, EncoderPutsItsOpenersSchedulingBack) {
  const auto dir = testing::temp_dir("video_sched");
  const int before = sched_getscheduler(0);
  ASSERT_EQ(before, SCHED_OTHER);
  int during = -1;
  {
    auto first = std::make_unique<VideoEncoder>(dir / "a.mp4", 64, 64, 10);
    ASSERT_EQ(first->encoder_name(), "libsvtav1");
    during = sched_getscheduler(0);
    VideoEncoder second(dir / "b.mp4", 64, 64, 10);
    for (int t = 0; t < 3; ++t) {
      first->add_frame(testing::test_image(64, 64, t, 0).view());
      second.add_frame(testing::test_image(64, 64, t, 1).view());
    }
    first->finish();
    first.reset();
    EXPECT_EQ(sched_getscheduler(0), during) << "changed while the second encoder lives";
    second.add_frame(testing::test_image(64, 64, 3, 1).view());
    second.finish();
  }
  if (during == SCHED_OTHER) std::printf("libsvtav1 left the scheduling alone (not root?)\n");
  EXPECT_EQ(sched_getscheduler(0), before) << "while encoding it was " << during;
  int later_policy = -1;
  std::thread later([&] { later_policy = sched_getscheduler(0); });
  later.join();
  EXPECT_EQ(later_policy, SCHED_OTHER);
  EXPECT_EQ(probe_video(dir / "b.mp4").frames, 4);
  std::filesystem::remove_all(dir);
}
}  // namespace
}  // namespace gp::io
