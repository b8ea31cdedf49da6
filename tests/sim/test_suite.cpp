#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "io/lerobot.h"
#include "sim/suite.h"

namespace fs = std::filesystem;

namespace gp::sim {
namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::string s(fs::file_size(p), '\0');
  f.read(s.data(), static_cast<std::streamsize>(s.size()));
  return s;
}

SuiteOptions small(const fs::path& out) {
  SuiteOptions o;
  o.out = out;
  o.tasks = {TaskId::kT6, TaskId::kT5};
  o.episodes_per_task = 1;
  o.seed = 77;
  o.sim.head_size = 96;
  o.sim.fps = 10;
  return o;
}

class SimSuite : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("gp_sim_suite_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            std::to_string(reinterpret_cast<std::uintptr_t>(this)));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(SimSuite, SameSeedSameBytes) {
  write_suite(small(dir_ / "a"));
  write_suite(small(dir_ / "b"));
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(dir_ / "a"))
    if (e.is_regular_file()) files.push_back(fs::relative(e.path(), dir_ / "a"));
  ASSERT_GT(files.size(), 6u);
  int videos = 0;
  for (const fs::path& rel : files) {
    ASSERT_TRUE(fs::exists(dir_ / "b" / rel)) << rel;
    EXPECT_TRUE(slurp(dir_ / "a" / rel) == slurp(dir_ / "b" / rel)) << rel << " differs";
    videos += rel.extension() == ".mp4";
  }
  EXPECT_EQ(videos, 3);
  auto other = small(dir_ / "c");
  other.seed = 78;
  write_suite(other);
  EXPECT_NE(slurp(dir_ / "a" / "meta" / "sim_truth.json"), slurp(dir_ / "c" / "meta" / "sim_truth.json"));
}

TEST_F(SimSuite, DatasetOpensWithTheValuesWritten) {
  const auto opts = small(dir_ / "ds");
  const auto summary = write_suite(opts);
  auto ds = io::LeRobotDataset::open(opts.out);
  EXPECT_EQ(ds.codebase_version(), "v3.0");
  EXPECT_EQ(ds.fps(), 10);
  ASSERT_EQ(ds.num_episodes(), 2);
  EXPECT_EQ(ds.total_frames(), summary.frames);
  EXPECT_EQ(ds.features()["observation.gaze"]["names"], nlohmann::json({"x", "y"}));
  EXPECT_EQ(ds.features()["observation.state"]["names"][0], "right_waist");
  ASSERT_EQ(ds.cameras().size(), 3u);

  const nlohmann::json truth = nlohmann::json::parse(slurp(opts.out / "meta" / "sim_truth.json"));
  ASSERT_EQ(truth["episodes"].size(), 2u);
  for (std::int64_t k = 0; k < 2; ++k) {
    const std::int64_t ep = k;
    const TaskId task = opts.tasks[k];
    EpisodeGenerator gen(task, episode_seed(opts.seed, task, 0), opts.sim);
    const EpisodeData& d = gen.data();
    EXPECT_EQ(ds.episode(ep).tasks.at(0), d.instruction);
    EXPECT_EQ(truth["episodes"][k]["task"], task_key(task));
    const io::Column gaze = ds.read_column(ep, "observation.gaze");
    const io::Column valid = ds.read_column(ep, "observation.gaze_valid");
    const io::Column state = ds.read_column(ep, "observation.state");
    ASSERT_EQ(static_cast<int>(gaze.values.size()), 2 * d.length);
    for (int i = 0; i < d.length; ++i) {
      EXPECT_FLOAT_EQ(static_cast<float>(gaze.at(i, 0)), static_cast<float>(d.gaze[i].x));
      EXPECT_FLOAT_EQ(static_cast<float>(gaze.at(i, 1)), static_cast<float>(d.gaze[i].y));
      EXPECT_EQ(valid.at(i) != 0.0, d.gaze_valid[i] != 0);
      EXPECT_FLOAT_EQ(static_cast<float>(state.at(i, 3)), static_cast<float>(d.state[i][3]));
    }
    FrameImages im;
    const int f = d.length / 2;
    gen.render(f, im);
    const ImageRGB8 decoded = ds.read_frame(ep, "observation.images.cam_high", f);
    ASSERT_EQ(decoded.width, im.head.width);
    double diff = 0.0;
    for (std::size_t i = 0; i < decoded.data.size(); ++i) diff += std::abs(decoded.data[i] - im.head.data[i]);
    EXPECT_LT(diff / decoded.data.size(), 10.0) << "decoded head frame matches the rendering";
  }
}

TEST_F(SimSuite, BadOptionsAreUserErrors) {
  auto o = small(dir_ / "x");
  o.episodes_per_task = 0;
  EXPECT_THROW(write_suite(o), UserError);
  o = small(dir_);
  EXPECT_THROW(write_suite(o), UserError);  // exists
  EXPECT_THROW(parse_task_list("t1,t9"), UserError);
  EXPECT_THROW(parse_task_list("t1,t1"), UserError);
  EXPECT_EQ(parse_task_list("T3,t1").size(), 2u);
  o = small(dir_ / "x");
  o.seed = kFirstEvalSeed;  // evaluation seeds are not training data
  EXPECT_THROW(write_suite(o), UserError);
  EXPECT_FALSE(fs::exists(dir_ / "x"));
  o.allow_eval_seeds = true;
  o.tasks = {TaskId::kT5};
  EXPECT_NO_THROW(write_suite(o));
}

}  // namespace
}  // namespace gp::sim
