// LeRobot v3.0 <-> v2.1 conversion: lossless columns, tasks and stats; video packets copied
// where an episode starts on a keyframe; atomic, refuses to overwrite, restartable; bad v2.1
// input is a named error with nothing written.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "io/convert.h"
#include "io/lerobot.h"
#include "io/video.h"
#include "test_util.h"

namespace gp::io {
namespace {
using namespace gp::io::testing;
namespace fs = std::filesystem;

std::vector<ImageRGB8> frames_of(const LeRobotDataset& ds, std::int64_t ep, const std::string& cam) {
  std::vector<ImageRGB8> out;
  auto r = ds.open_video(ep, cam);
  ImageRGB8 img;
  while (r->next(img)) out.push_back(img);
  return out;
}

// Every numeric column, task, episode and (stored keys of the) stats of `a` equal `b`'s; the
// frames are identical where `exact`, else within codec error.
void expect_same(const LeRobotDataset& a, const LeRobotDataset& b, bool exact_frames) {
  ASSERT_EQ(a.num_episodes(), b.num_episodes());
  EXPECT_EQ(a.tasks(), b.tasks());
  EXPECT_EQ(a.fps(), b.fps());
  EXPECT_EQ(a.total_frames(), b.total_frames());
  ASSERT_EQ(a.cameras().size(), b.cameras().size());
  for (std::int64_t e = 0; e < a.num_episodes(); ++e) {
    EXPECT_EQ(a.episode(e).tasks, b.episode(e).tasks);
    const auto ca = a.read_columns(e), cb = b.read_columns(e);
    ASSERT_EQ(ca.size(), cb.size());
    for (const auto& [name, col] : ca) {
      ASSERT_TRUE(cb.count(name)) << name;
      EXPECT_EQ(col.values, cb.at(name).values) << "episode " << e << " column " << name;
      EXPECT_EQ(col.dtype, cb.at(name).dtype) << name;
    }
    const auto& sa = a.episode_stats(e);
    const auto& sb = b.episode_stats(e);
    for (const auto& [name, entry] : sb.items()) {
      ASSERT_TRUE(sa.contains(name)) << name;
      for (const char* k : {"min", "max", "mean", "std", "count"}) {
        std::vector<double> x, y;
        auto flat = [](const nlohmann::json& j, std::vector<double>& out, auto& self) -> void {
          if (j.is_array()) {
            for (const auto& v : j) self(v, out, self);
          } else {
            out.push_back(j.is_boolean() ? (j.get<bool>() ? 1.0 : 0.0) : j.get<double>());
          }
        };
        flat(sa[name][k], x, flat);
        flat(entry[k], y, flat);
        EXPECT_EQ(x, y) << "episode " << e << " stats " << name << "/" << k;
      }
    }
    for (const auto& cam : a.cameras()) {
      const auto fa = frames_of(a, e, cam.key), fb = frames_of(b, e, cam.key);
      ASSERT_EQ(fa.size(), fb.size()) << cam.key;
      for (std::size_t i = 0; i < fa.size(); ++i) {
        if (exact_frames) {
          EXPECT_EQ(fa[i].data, fb[i].data) << "episode " << e << " " << cam.key << " frame " << i;
        } else {
          EXPECT_LT(mean_abs_diff(fa[i], fb[i]), 3.0) << "episode " << e << " " << cam.key << " frame " << i;
        }
      }
    }
  }
}

TEST(Convert, V3ToV21AndBackIsLossless) {
  const fs::path dir = temp_dir("convert_rt");
  write_small(dir / "v3", 3, 2);
  std::vector<std::string> log;
  ConvertOptions o{dir / "v3", dir / "v21", "v2.1", {}, [&](const std::string& l) { log.push_back(l); }, {}};
  const auto s = convert_dataset(o);
  EXPECT_EQ(s.from, "v3.0");
  EXPECT_EQ(s.episodes, 3);
  EXPECT_EQ(s.frames, 18);
  // Lengths 5, 6, 7 with a keyframe every 2 frames: episode 0 starts at frame 0 (copied),
  // episodes 1 and 2 at frames 5 and 11 (re-encoded), for each of the 2 cameras.
  EXPECT_EQ(s.videos_copied, 2);
  EXPECT_EQ(s.videos_reencoded, 4);
  EXPECT_EQ(log.size(), 4u);
  const auto v3 = LeRobotDataset::open(dir / "v3");
  const auto v21 = LeRobotDataset::open(dir / "v21");
  EXPECT_EQ(v21.codebase_version(), "v2.1");
  expect_same(v3, v21, false);
  // Copied episode: bit-identical decode.
  for (const auto& cam : v3.cameras()) {
    const auto fa = frames_of(v3, 0, cam.key), fb = frames_of(v21, 0, cam.key);
    for (std::size_t i = 0; i < fa.size(); ++i) EXPECT_EQ(fa[i].data, fb[i].data);
  }
  // Back to v3.0: every v2.1 episode starts on a keyframe, so all packets are copied.
  const auto s2 = convert_dataset({dir / "v21", dir / "v3b", "v3.0", {}, {}, {}});
  EXPECT_EQ(s2.videos_copied, 6);
  EXPECT_EQ(s2.videos_reencoded, 0);
  const auto v3b = LeRobotDataset::open(dir / "v3b");
  EXPECT_EQ(v3b.codebase_version(), "v3.0");
  expect_same(v21, v3b, true);
  EXPECT_TRUE(v3b.episode_stats(1)["observation.state"].contains("q50"));
  EXPECT_TRUE(fs::is_regular_file(dir / "v3b/meta/stats.json"));
  fs::remove_all(dir);
}

TEST(Convert, RefusesExistingOutputAndRestartsAfterAKill) {
  const fs::path dir = temp_dir("convert_atomic");
  write_small(dir / "v3", 2, 1);
  fs::create_directories(dir / "taken");
  try {
    convert_dataset({dir / "v3", dir / "taken", "v2.1", {}, {}, {}});
    FAIL() << "overwrote";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("already exists"), std::string::npos) << e.what();
  }
  // A run killed mid-way leaves only its hidden temporary directory (no info.json at --out).
  const pid_t child = fork();
  if (child == 0) {
    ConvertOptions o{dir / "v3", dir / "out", "v2.1", {}, [](const std::string&) { _exit(0); }, {}};
    try {
      convert_dataset(o);
    } catch (...) {
    }
    _exit(1);
  }
  int status = 0;
  waitpid(child, &status, 0);
  EXPECT_FALSE(fs::exists(dir / "out"));
  int temps = 0;
  for (const auto& e : fs::directory_iterator(dir))
    temps += e.path().filename().string().rfind(".out.tmp-", 0) == 0;
  EXPECT_EQ(temps, 1);
  const auto s = convert_dataset({dir / "v3", dir / "out", "v2.1", {}, {}, {}});
  EXPECT_EQ(s.stale_removed, 1);
  temps = 0;
  for (const auto& e : fs::directory_iterator(dir))
    temps += e.path().filename().string().rfind(".out.tmp-", 0) == 0;
  EXPECT_EQ(temps, 0);
  EXPECT_NO_THROW(LeRobotDataset::open(dir / "out"));
  fs::remove_all(dir);
}

// x264's defaults (ours and lerobot's) put B-frames in H.264 streams, so the fixture makes both
// episodes' files with the ffmpeg CLI from the dataset's own frames: episode 0 with B-frames,
// episode 1 without.
TEST(Convert, H264WithBFramesIsReencodedNotCopied) {
  const fs::path dir = temp_dir("convert_bframes");
  write_small(dir / "ds", 2, 1, VideoCodec::kH264, "v2.1");
  const fs::path videos = dir / "ds/videos/chunk-000/observation.images.cam_high";
  for (int ep = 0; ep < 2; ++ep) {
    const fs::path raw = dir / ("ep" + std::to_string(ep) + ".rgb");
    {
      std::ofstream out(raw, std::ios::binary);
      for (int t = 0; t < 5 + ep; ++t) {
        const ImageRGB8 img = test_image(64, 64, t, 0);
        out.write(reinterpret_cast<const char*>(img.data.data()),
                  static_cast<std::streamsize>(img.data.size()));
      }
    }
    const fs::path video = videos / ("episode_00000" + std::to_string(ep) + ".mp4");
    const std::string cmd = "ffmpeg -loglevel error -y -f rawvideo -pix_fmt rgb24 -s 64x64 -r 10 -i '" +
                            raw.string() + "' -c:v libx264 -pix_fmt yuv420p -g 50 -x264-params " +
                            (ep == 0 ? "bframes=2:b-adapt=0" : "bframes=0") + " '" + video.string() + "'";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
  std::string why;
  EXPECT_FALSE(can_copy_segment(videos / "episode_000000.mp4", 0.0, 0.5, &why));
  EXPECT_EQ(why, "the stream reorders frames (B-frames)");
  EXPECT_TRUE(can_copy_segment(videos / "episode_000001.mp4", 0.0, 0.6, &why)) << why;

  std::vector<std::string> log;
  ConvertOptions o{dir / "ds", dir / "out", "v2.1", {}, {}, {}};
  o.log = [&](const std::string& line) { log.push_back(line); };
  const ConvertSummary s = convert_dataset(o);
  EXPECT_EQ(s.videos_reencoded, 1);
  EXPECT_EQ(s.videos_copied, 1);
  bool said = false;
  for (const auto& l : log)
    said |= l.find("episode 0") != std::string::npos && l.find("B-frames") != std::string::npos;
  EXPECT_TRUE(said) << ::testing::PrintToString(log);
  const auto out = LeRobotDataset::open(dir / "out");
  const auto frames = frames_of(out, 0, "observation.images.cam_high");
  ASSERT_EQ(frames.size(), 5u);
  // In display order: each frame is nearest to its own source picture (the square moves 3 px a frame).
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const double own = mean_abs_diff(frames[i], test_image(64, 64, static_cast<int>(i), 0));
    EXPECT_LT(own, 6.0) << "frame " << i;
    for (int j = 0; j < 5; ++j) {
      if (j != static_cast<int>(i)) {
        EXPECT_LT(own, mean_abs_diff(frames[i], test_image(64, 64, j, 0))) << i << " vs " << j;
      }
    }
  }
  fs::remove_all(dir);
}

class BadV21 : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    base_ = temp_dir("bad_v21_base");
    write_small(base_ / "ds", 3, 1, VideoCodec::kAv1, "v2.1");
  }
  static void TearDownTestSuite() { fs::remove_all(base_); }
  void SetUp() override {
    dir_ =
        temp_dir(std::string("bad_v21_") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::copy(base_ / "ds", dir_ / "ds", fs::copy_options::recursive);
  }
  void TearDown() override { fs::remove_all(dir_); }
  static std::string read(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  static void write(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::trunc) << s; }
  // Converts to v3.0; returns the error and checks nothing was written.
  std::string convert_error() const {
    std::string msg;
    try {
      convert_dataset({dir_ / "ds", dir_ / "out", "v3.0", {}, {}, {}});
    } catch (const UserError& e) {
      msg = e.what();
    }
    EXPECT_FALSE(fs::exists(dir_ / "out"));
    for (const auto& e : fs::directory_iterator(dir_)) EXPECT_EQ(e.path().filename(), "ds") << e.path();
    return msg;
  }
  static inline fs::path base_;
  fs::path dir_;
};

TEST_F(BadV21, MissingEpisodeFile) {
  fs::remove(dir_ / "ds/data/chunk-000/episode_000001.parquet");
  const std::string msg = convert_error();
  EXPECT_NE(msg.find("data/chunk-000/episode_000001.parquet: data file of episode 1 missing"),
            std::string::npos)
      << msg;
  fs::copy(base_ / "ds/data/chunk-000/episode_000001.parquet",
           dir_ / "ds/data/chunk-000/episode_000001.parquet");
  fs::remove(dir_ / "ds/videos/chunk-000/observation.images.cam_high/episode_000002.mp4");
  const std::string msg2 = convert_error();
  EXPECT_NE(
      msg2.find("episode_000002.mp4: video file of episode 2, camera 'observation.images.cam_high' missing"),
      std::string::npos)
      << msg2;
}

TEST_F(BadV21, JsonlLineThatIsNotJson) {
  std::string text = read(dir_ / "ds/meta/episodes.jsonl");
  text.insert(text.find('\n') + 1, "{\"episode_index\": 1, \"tasks\": [\"x\"\n");
  write(dir_ / "ds/meta/episodes.jsonl", text);
  const std::string msg = convert_error();
  EXPECT_NE(msg.find("meta/episodes.jsonl:2: malformed JSON line"), std::string::npos) << msg;
  write(dir_ / "ds/meta/episodes.jsonl", read(base_ / "ds/meta/episodes.jsonl"));
  write(dir_ / "ds/meta/tasks.jsonl", "not json\n");
  EXPECT_NE(convert_error().find("meta/tasks.jsonl:1: malformed JSON line"), std::string::npos);
}

TEST_F(BadV21, EpisodeIndexGap) {
  std::string text = read(dir_ / "ds/meta/episodes.jsonl");
  const std::string from = "\"episode_index\": 2", to = "\"episode_index\": 3";
  const auto pos = text.find(from);
  ASSERT_NE(pos, std::string::npos) << text;
  text.replace(pos, from.size(), to);
  write(dir_ / "ds/meta/episodes.jsonl", text);
  const std::string msg = convert_error();
  EXPECT_NE(msg.find("meta/episodes.jsonl: episode_index gap: expected episode 2, found 3"),
            std::string::npos)
      << msg;
}

TEST_F(BadV21, StatsEntryOfTheWrongShape) {
  std::string text = read(dir_ / "ds/meta/episodes_stats.jsonl");
  const auto line2 = text.find('\n') + 1;
  auto j = nlohmann::json::parse(text.substr(line2, text.find('\n', line2) - line2));
  j["stats"]["observation.state"]["mean"] = {0.1, 0.2, 0.3};
  text.replace(line2, text.find('\n', line2) - line2, j.dump());
  write(dir_ / "ds/meta/episodes_stats.jsonl", text);
  const std::string msg = convert_error();
  EXPECT_NE(msg.find("meta/episodes_stats.jsonl: line 2 (episode 1): stats 'observation.state/mean' has "
                     "shape [3], expected [4]"),
            std::string::npos)
      << msg;
}

TEST_F(BadV21, ImageAndStringFeaturesAreRefusedByName) {
  for (const char* dtype : {"image", "string"}) {
    auto info = nlohmann::ordered_json::parse(read(dir_ / "ds/meta/info.json"));
    info["features"]["observation.extra"] = {{"dtype", dtype}, {"shape", {1}}, {"names", nullptr}};
    write(dir_ / "ds/meta/info.json", info.dump(4));
    const std::string msg = convert_error();
    EXPECT_NE(msg.find("meta/info.json: feature 'observation.extra' has dtype '" + std::string(dtype) +
                       "', which convert does not carry"),
              std::string::npos)
        << msg;
  }
}

TEST_F(BadV21, TaskIndexOutsideTheTasksTableIsNamed) {
  std::string tasks = read(dir_ / "ds/meta/tasks.jsonl");
  ASSERT_NE(tasks.find("stack yellow bowls"), std::string::npos) << tasks;
  write(dir_ / "ds/meta/tasks.jsonl", tasks.substr(0, tasks.find('\n') + 1));
  const std::string msg = convert_error();
  EXPECT_NE(msg.find(": episode 1: task_index 1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("is not in the tasks table"), std::string::npos) << msg;
}

}  // namespace
}  // namespace gp::io
