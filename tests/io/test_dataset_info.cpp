// `gazeprompt info` validates what it summarises: for every kind of damage the reader rejects,
// either open() fails naming the file, or describe_dataset() lists a problem naming it (at the
// summary depth when the summary reads that file, else at the every-file depth of --check).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>

#include "core/error.h"
#include "io/dataset_info.h"
#include "support/prerequisite.h"
#include "test_util.h"

namespace gp::io {
namespace {
using namespace gp::io::testing;
namespace fs = std::filesystem;

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
void write(const fs::path& p, const std::string& s) {
  std::ofstream(p, std::ios::binary | std::ios::trunc) << s;
}

const char* kVideo = "videos/observation.images.cam_high/chunk-000/file-000.mp4";
const char* kData = "data/chunk-000/file-000.parquet";

class DatasetInfo : public ::testing::Test {
 public:
  static void SetUpTestSuite() {
    base_ = temp_dir("info_base");
    write_small(base_ / "ds", 3, 1);
  }
  static void TearDownTestSuite() { fs::remove_all(base_); }
  void SetUp() override {
    dir_ = temp_dir(std::string("info_") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    root_ = dir_ / "ds";
  }
  void TearDown() override { fs::remove_all(dir_); }
  void fresh() const {
    fs::remove_all(root_);
    fs::copy(base_ / "ds", root_, fs::copy_options::recursive);
  }
  void edit_info(const std::function<void(nlohmann::json&)>& f) const {
    auto j = nlohmann::json::parse(read(root_ / "meta/info.json"));
    f(j);
    write(root_ / "meta/info.json", j.dump());
  }
  static std::string joined(const nlohmann::json& summary) {
    std::string s;
    for (const auto& p : summary["problems"]) s += p.get<std::string>() + "\n";
    return s;
  }

  static inline fs::path base_;
  fs::path dir_, root_;
};

TEST_F(DatasetInfo, HealthyDatasetHasNoProblemsAtEitherDepth) {
  fresh();
  const auto ds = LeRobotDataset::open(root_);
  for (InfoDepth d : {InfoDepth::kSummary, InfoDepth::kEveryFile}) {
    const auto s = describe_dataset(ds, d);
    EXPECT_TRUE(s["problems"].empty()) << joined(s);
    // 5 + 6 + 7 frames, gaze_valid false on t % 3 == 2: 1 + 2 + 2 of 18 invalid.
    EXPECT_NEAR(s["gaze_coverage"].get<double>(), 13.0 / 18.0, 1e-12);
    EXPECT_EQ(s["total_frames"], 18);
  }
  EXPECT_NE(describe_text(describe_dataset(ds)).find("check:"), std::string::npos);
}

// The case: info.json declares observation.gaze [3], the parquet holds 2 values per row.
// Coverage comes from gaze_valid, so the old summary never read the gaze column.
TEST_F(DatasetInfo, GazeShapeDisagreeingWithParquetIsNamed) {
  fresh();
  edit_info([](auto& j) { j["features"]["observation.gaze"]["shape"] = {3}; });
  const auto s = describe_dataset(LeRobotDataset::open(root_));
  ASSERT_EQ(s["problems"].size(), 3u) << joined(s);  // one per episode
  const std::string p = s["problems"][0];
  EXPECT_NE(p.find(kData), std::string::npos) << p;
  EXPECT_NE(p.find("column 'observation.gaze'"), std::string::npos) << p;
  EXPECT_NE(p.find("info.json shape says 3"), std::string::npos) << p;
  EXPECT_NE(describe_text(s).find("problems (3):"), std::string::npos);
  // No episode read cleanly: coverage is not measured, not 0%.
  EXPECT_TRUE(s["gaze_coverage"].is_null());
  EXPECT_NE(describe_text(s).find("gaze coverage: not measured"), std::string::npos);
}

struct Damage {
  const char* name;
  std::function<void(const DatasetInfo&, const fs::path&)> apply;
  const char* expect;  // substring of the error or of a problem
  bool summary_finds;  // the default depth must find it (else only --check)
};

TEST_F(DatasetInfo, EveryKindOfDamageIsNamed) {
  const std::vector<Damage> damages = {
      {"state shape",
       [](const DatasetInfo& t, const fs::path&) {
         t.edit_info([](auto& j) { j["features"]["observation.state"]["shape"] = {5}; });
       },
       "column 'observation.state'", true},
      {"declared column missing",
       [](const DatasetInfo& t, const fs::path&) {
         t.edit_info([](auto& j) {
           j["features"]["observation.extra"] = {{"dtype", "float32"}, {"shape", {1}}, {"names", nullptr}};
         });
       },
       "column 'observation.extra' declared in meta/info.json is missing", true},
      {"data parquet missing", [](const DatasetInfo&, const fs::path& r) { fs::remove(r / kData); },
       "parquet file not found", true},
      {"data parquet truncated",
       [](const DatasetInfo&, const fs::path& r) {
         const std::string s = read(r / kData);
         write(r / kData, s.substr(0, s.size() / 2));
       },
       kData, true},
      {"video missing", [](const DatasetInfo&, const fs::path& r) { fs::remove(r / kVideo); },
       "video file not found", true},
      {"video not an mp4",
       [](const DatasetInfo&, const fs::path& r) { write(r / kVideo, "not an mp4 at all"); }, kVideo, true},
      {"video truncated",
       [](const DatasetInfo&, const fs::path& r) {
         const std::string s = read(r / kVideo);
         write(r / kVideo, s.substr(0, s.size() / 3));
       },
       kVideo, false},
      {"camera size",
       [](const DatasetInfo& t, const fs::path&) {
         t.edit_info([](auto& j) {
           auto& cam = j["features"]["observation.images.cam_high"];
           cam["shape"] = {32, 48, 3};
           if (cam.contains("info")) {
             cam["info"]["video.height"] = 32;
             cam["info"]["video.width"] = 48;
           }
         });
       },
       "decodes at 64x64 but", true},
      {"total_frames",
       [](const DatasetInfo& t, const fs::path&) { t.edit_info([](auto& j) { j["total_frames"] = 19; }); },
       "total_frames is 19 but the episodes' lengths add up to 18", true},
      {"total_episodes",
       [](const DatasetInfo& t, const fs::path&) { t.edit_info([](auto& j) { j["total_episodes"] = 4; }); },
       "total_episodes is 4", true},
      {"info.json missing", [](const DatasetInfo&, const fs::path& r) { fs::remove(r / "meta/info.json"); },
       "meta/info.json", true},
      {"info.json malformed",
       [](const DatasetInfo&, const fs::path& r) {
         const std::string s = read(r / "meta/info.json");
         write(r / "meta/info.json", s.substr(0, s.size() / 2));
       },
       "meta/info.json: malformed JSON", true},
      {"fps", [](const DatasetInfo& t, const fs::path&) { t.edit_info([](auto& j) { j["fps"] = 0; }); },
       "'fps' must be a positive integer", true},
      {"version",
       [](const DatasetInfo& t, const fs::path&) {
         t.edit_info([](auto& j) { j["codebase_version"] = "v9.0"; });
       },
       "unsupported codebase_version 'v9.0'", true},
      {"tasks truncated",
       [](const DatasetInfo&, const fs::path& r) {
         const std::string s = read(r / "meta/tasks.parquet");
         write(r / "meta/tasks.parquet", s.substr(0, s.size() / 2));
       },
       "meta/tasks.parquet", true},
      {"episodes metadata truncated",
       [](const DatasetInfo&, const fs::path& r) {
         const auto p = r / "meta/episodes/chunk-000/file-000.parquet";
         const std::string s = read(p);
         write(p, s.substr(0, s.size() * 7 / 10));
       },
       "meta/episodes/chunk-000/file-000.parquet", true},
  };
  for (const auto& d : damages) {
    fresh();
    d.apply(*this, root_);
    std::string at_open, summary, every;
    try {
      const auto ds = LeRobotDataset::open(root_);
      summary = joined(describe_dataset(ds, InfoDepth::kSummary));
      every = joined(describe_dataset(ds, InfoDepth::kEveryFile));
    } catch (const UserError& e) {
      at_open = e.what();
    }
    if (!at_open.empty()) {
      EXPECT_NE(at_open.find(d.expect), std::string::npos) << d.name << ": " << at_open;
      continue;
    }
    EXPECT_NE(every.find(d.expect), std::string::npos) << d.name << " (--check): " << every;
    if (d.summary_finds) {
      EXPECT_NE(summary.find(d.expect), std::string::npos) << d.name << ": " << summary;
    }
  }
}

// Through the CLI: exit 1, the mismatch on stdout (text and --json); a healthy dataset exits 0.
TEST_F(DatasetInfo, CliExitsOneNamingTheMismatch) {
  const char* bin = std::getenv("GP_BIN_DIR");
  const std::string gp = std::string(bin ? bin : "") + "/gazeprompt";
  GP_REQUIRE(bin != nullptr && fs::exists(gp), "the gazeprompt binary in GP_BIN_DIR");
  const auto run = [&](const std::string& args, std::string& out) {
    const std::string log = (dir_ / "log").string();
    const int w = std::system((gp + " info " + args + " >" + log + " 2>&1").c_str());
    out = read(log);
    return WIFEXITED(w) ? WEXITSTATUS(w) : -1;
  };
  fresh();
  std::string out;
  EXPECT_EQ(run(root_.string(), out), 0) << out;
  EXPECT_EQ(run("--check " + root_.string(), out), 0) << out;
  EXPECT_NE(out.find("every file read, no problems"), std::string::npos) << out;
  edit_info([](auto& j) { j["features"]["observation.gaze"]["shape"] = {3}; });
  EXPECT_EQ(run(root_.string(), out), 1) << out;
  EXPECT_NE(out.find("info.json shape says 3"), std::string::npos) << out;
  EXPECT_NE(out.find("3 problem(s)"), std::string::npos) << out;
  EXPECT_EQ(run("--json " + root_.string(), out), 1) << out;
  // stdout (the JSON) and stderr (the problem count) share the log.
  const auto j = nlohmann::json::parse(out.substr(out.find('{'), out.rfind('}') + 1 - out.find('{')));
  EXPECT_EQ(j["problems"].size(), 3u);
  fresh();
  const std::string s = read(root_ / kVideo);
  write(root_ / kVideo, s.substr(0, s.size() / 3));
  EXPECT_EQ(run("--check " + root_.string(), out), 1) << out;
  EXPECT_NE(out.find(kVideo), std::string::npos) << out;
}

}  // namespace
}  // namespace gp::io
