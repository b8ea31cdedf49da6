// Bad input never crashes: every case below must throw gp::UserError naming the file.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "core/error.h"
#include "io/lerobot.h"
#include "io/video.h"
#include "test_util.h"

namespace gp::io {
namespace {
using namespace gp::io::testing;
namespace fs = std::filesystem;

class BadInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    base_ = temp_dir("bad_base");
    write_small(base_ / "ds", 2, 1);
  }
  static void TearDownTestSuite() { fs::remove_all(base_); }
  void SetUp() override {
    dir_ = temp_dir(std::string("bad_") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    root_ = dir_ / "ds";
    fs::copy(base_ / "ds", root_, fs::copy_options::recursive);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Runs open + every read; returns the UserError message, or "" on success.
  std::string load_all() const {
    try {
      auto ds = LeRobotDataset::open(root_);
      for (std::int64_t i = 0; i < ds.num_episodes(); ++i) {
        const auto ep = ds.episode_index_at(i);
        ds.read_columns(ep);
        for (const auto& c : ds.cameras()) {
          auto r = ds.open_video(ep, c.key);
          ImageRGB8 img;
          while (r->next(img)) {
          }
        }
      }
      return "";
    } catch (const UserError& e) {
      return e.what();
    }
  }
  static std::string read(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  static void write(const fs::path& p, const std::string& s) {
    std::ofstream(p, std::ios::binary | std::ios::trunc) << s;
  }
  static void truncate(const fs::path& p, double keep) {
    const std::string s = read(p);
    write(p, s.substr(0, static_cast<std::size_t>(s.size() * keep)));
  }
  void edit_info(const std::function<void(nlohmann::json&)>& f) const {
    auto j = nlohmann::json::parse(read(root_ / "meta/info.json"));
    f(j);
    write(root_ / "meta/info.json", j.dump());
  }

  static inline fs::path base_;
  fs::path dir_, root_;
};

TEST_F(BadInput, IntactLoads) { EXPECT_EQ(load_all(), ""); }

TEST_F(BadInput, MissingInfoJson) {
  fs::remove(root_ / "meta/info.json");
  const std::string msg = load_all();
  EXPECT_NE(msg.find("meta/info.json"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not found"), std::string::npos) << msg;
}

TEST_F(BadInput, CorruptInfoJson) {
  truncate(root_ / "meta/info.json", 0.5);
  const std::string msg = load_all();
  EXPECT_NE(msg.find("meta/info.json: malformed JSON"), std::string::npos) << msg;
}

TEST_F(BadInput, BadFieldsInInfoJson) {
  edit_info([](auto& j) { j["fps"] = -3; });
  EXPECT_NE(load_all().find("'fps' must be a positive integer, got -3"), std::string::npos) << load_all();
  edit_info([](auto& j) {
    j["fps"] = 10;
    j["features"]["action"]["shape"] = "four";
  });
  EXPECT_NE(load_all().find("feature 'action': 'shape'"), std::string::npos) << load_all();
  edit_info([](auto& j) {
    j["features"]["action"]["shape"] = {4};
    j["codebase_version"] = "v9.0";
  });
  EXPECT_NE(load_all().find("unsupported codebase_version 'v9.0'"), std::string::npos) << load_all();
}

TEST_F(BadInput, ShapeDisagreesWithInfoJson) {
  edit_info([](auto& j) { j["features"]["observation.state"]["shape"] = {5}; });
  const std::string msg = load_all();
  EXPECT_NE(msg.find("data/chunk-000/file-000.parquet: column 'observation.state'"), std::string::npos)
      << msg;
  EXPECT_NE(msg.find("info.json shape says 5"), std::string::npos) << msg;
}

TEST_F(BadInput, FeatureMissingFromParquet) {
  edit_info([](auto& j) {
    j["features"]["observation.extra"] = {{"dtype", "float32"}, {"shape", {1}}, {"names", nullptr}};
  });
  const std::string msg = load_all();
  EXPECT_NE(msg.find("column 'observation.extra' declared in meta/info.json is missing"), std::string::npos)
      << msg;
}

TEST_F(BadInput, MissingOrCorruptParquet) {
  fs::remove(root_ / "data/chunk-000/file-000.parquet");
  EXPECT_NE(load_all().find("file-000.parquet: parquet file not found"), std::string::npos) << load_all();
  for (double keep : {0.0, 0.3, 0.9}) {
    fs::copy_file(base_ / "ds/data/chunk-000/file-000.parquet", root_ / "data/chunk-000/file-000.parquet",
                  fs::copy_options::overwrite_existing);
    truncate(root_ / "data/chunk-000/file-000.parquet", keep);
    const std::string msg = load_all();
    EXPECT_NE(msg.find("data/chunk-000/file-000.parquet"), std::string::npos) << keep << ": " << msg;
  }
  truncate(root_ / "meta/tasks.parquet", 0.5);
  EXPECT_NE(load_all().find("meta/tasks.parquet"), std::string::npos) << load_all();
  fs::copy_file(base_ / "ds/meta/tasks.parquet", root_ / "meta/tasks.parquet",
                fs::copy_options::overwrite_existing);
  truncate(root_ / "meta/episodes/chunk-000/file-000.parquet", 0.7);
  EXPECT_NE(load_all().find("meta/episodes/chunk-000/file-000.parquet"), std::string::npos) << load_all();
}

TEST_F(BadInput, MissingTruncatedOrCorruptVideo) {
  const fs::path mp4 = root_ / "videos/observation.images.cam_high/chunk-000/file-000.mp4";
  fs::remove(mp4);
  EXPECT_NE(load_all().find("file-000.mp4: video file not found"), std::string::npos) << load_all();
  write(mp4, "this is not an mp4 file at all");
  EXPECT_NE(load_all().find("file-000.mp4"), std::string::npos) << load_all();
  const std::string good = read(base_ / "ds/videos/observation.images.cam_high/chunk-000/file-000.mp4");
  write(mp4, good.substr(0, good.size() / 3));
  EXPECT_NE(load_all().find("file-000.mp4"), std::string::npos) << load_all();
}

TEST_F(BadInput, RandomAccessOutsideTolerance) {
  // No decoded frame can lie within a negative tolerance: UserError, not a wrong frame.
  auto ds = LeRobotDataset::open(root_);
  EXPECT_THROW(ds.read_frame(0, ds.cameras()[0].key, 0, -1.0), UserError);
}

// Deterministic mutation loop over the metadata files: each mutant must load or throw
// UserError; any other exception or a crash fails the test.
TEST_F(BadInput, FuzzMetadata) {
  std::mt19937 rng(12345);
  const std::vector<std::string> files = {"meta/info.json", "meta/episodes/chunk-000/file-000.parquet",
                                          "meta/tasks.parquet"};
  int errors = 0, ok = 0;
  for (const auto& rel : files) {
    const std::string original = read(base_ / "ds" / rel);
    for (int iter = 0; iter < 60; ++iter) {
      std::string s = original;
      const int kind = iter % 4;
      if (kind == 0) {
        s.resize(rng() % s.size());
      } else {
        const int flips = 1 + static_cast<int>(rng() % 8);
        for (int k = 0; k < flips; ++k) {
          const std::size_t pos = rng() % s.size();
          if (kind == 1)
            s[pos] = static_cast<char>(s[pos] ^ (1u << (rng() % 8)));
          else if (kind == 2)
            s[pos] = "0123456789{}[]\",:-.e"[rng() % 20];
          else
            s[pos] = static_cast<char>(rng() % 256);
        }
      }
      write(root_ / rel, s);
      try {
        auto ds = LeRobotDataset::open(root_);
        for (std::int64_t i = 0; i < ds.num_episodes(); ++i) ds.read_columns(ds.episode_index_at(i));
        ++ok;
      } catch (const UserError&) {
        ++errors;
      }
    }
    write(root_ / rel, original);
  }
  EXPECT_GT(errors, 50);
  EXPECT_EQ(ok + errors, 180);
}

TEST(VideoBadInput, EncoderRejectsBadArguments) {
  const fs::path dir = temp_dir("enc_bad");
  EXPECT_THROW(VideoEncoder(dir / "a.mp4", 63, 64, 10), UserError);
  EXPECT_THROW(VideoEncoder(dir / "a.mp4", 64, 64, 0), UserError);
  {
    VideoEncoder enc(dir / "b.mp4", 64, 64, 10);
    ImageRGB8 small(32, 32);
    EXPECT_THROW(enc.add_frame(small.view()), UserError);
  }
  EXPECT_FALSE(fs::exists(dir / "b.mp4"));  // destroyed without finish(): removed
  fs::remove_all(dir);
}

}  // namespace
}  // namespace gp::io
