#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "core/error.h"
#include "core/json_file.h"
#include "io/lerobot.h"
#include "prompt/cue_check.h"
#include "prompt/export.h"
#include "test_support.h"

namespace gp::prompt {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;
using testing::temporaries_of;
using testing::write_tiny_dataset;

std::string bytes(const fs::path& p) {
  std::string out(fs::file_size(p), '\0');
  std::ifstream in(p, std::ios::binary);
  in.read(out.data(), static_cast<std::streamsize>(out.size()));
  return out;
}

int cyan_pixels_near(const ImageRGB8& img, Vec2 c, int radius) {
  int n = 0;
  for (int y = std::max(0, int(c.y) - radius); y < std::min(img.height, int(c.y) + radius); ++y)
    for (int x = std::max(0, int(c.x) - radius); x < std::min(img.width, int(c.x) + radius); ++x) {
      const std::uint8_t* p = img.view().pixel(x, y);
      if (p[1] - p[0] > 60 && p[2] - p[0] > 60) ++n;
    }
  return n;
}

struct Exported {
  TempDir tmp;
  std::vector<testing::TinyEpisode> truth;
  Exported() { truth = write_tiny_dataset(tmp.path / "in", 2, 12, 224, 21); }
  ExportSummary run(const std::string& cue, const std::string& name, unsigned long long seed = 0) {
    ExportOptions o;
    o.in = tmp.path / "in";
    o.out = tmp.path / name;
    o.cue = cue;
    o.seed = seed;
    return export_dataset(o);
  }
};

TEST(Export, GazeCueDrawsOnlyTheHeadViewAndCopiesTheRest) {
  Exported x;
  const ExportSummary s = x.run("gaze", "out");
  EXPECT_EQ(s.frames, 24);
  EXPECT_EQ(s.invalid_gaze, 4);  // frames 3 and 10 of each episode
  EXPECT_EQ(s.drawn, 20);
  EXPECT_EQ(s.videos_encoded, 1);
  const fs::path in = x.tmp.path / "in", out = x.tmp.path / "out";
  EXPECT_EQ(temporaries_of(out), 0);
  // Every parquet data file, the wrist video, info.json and tasks are byte-identical.
  int compared = 0;
  for (const auto& e : fs::recursive_directory_iterator(in)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), in).generic_string();
    if (rel.rfind("data/", 0) == 0 || rel.rfind("videos/observation.images.cam_left_wrist/", 0) == 0 ||
        rel == "meta/info.json" || rel == "meta/tasks.parquet") {
      EXPECT_EQ(bytes(e.path()), bytes(out / rel)) << rel;
      ++compared;
    }
  }
  EXPECT_GE(compared, 4);

  const auto src = io::LeRobotDataset::open(in);
  const auto dst = io::LeRobotDataset::open(out);
  ASSERT_EQ(dst.num_episodes(), 2);
  for (int e = 0; e < 2; ++e) {
    for (int i : {2, 3, 9}) {
      const ImageRGB8 a = src.read_frame(e, "observation.images.cam_high", i);
      const ImageRGB8 b = dst.read_frame(e, "observation.images.cam_high", i);
      const Vec2 g = x.truth[e].gaze_raw[i];
      if (x.truth[e].gaze_valid[i]) {
        EXPECT_GT(cyan_pixels_near(b, g, 12), 15) << e << " " << i;
        EXPECT_LT(cyan_pixels_near(a, g, 12), 3);
      } else {
        EXPECT_LT(cyan_pixels_near(b, g, 12), 3) << "no crosshair without valid gaze";
      }
    }
  }
  // Stats: the head entry recomputed, the others untouched.
  const auto si = read_json_file(in / "meta/stats.json");
  const auto so = read_json_file(out / "meta/stats.json");
  EXPECT_EQ(si["observation.state"], so["observation.state"]);
  EXPECT_EQ(si["observation.images.cam_left_wrist"], so["observation.images.cam_left_wrist"]);
  EXPECT_NE(si["observation.images.cam_high"]["mean"], so["observation.images.cam_high"]["mean"]);
  // Sidecar: the recorded gaze, null where invalid.
  const CueSidecar side = read_cue_sidecar(out);
  ASSERT_EQ(side.points.size(), 2u);
  EXPECT_FALSE(side.points[0][3].has_value());
  ASSERT_TRUE(side.points[1][4].has_value());
  EXPECT_NEAR(side.points[1][4]->x, x.truth[1].gaze_raw[4].x, 1e-4);
  const CueCheckResult r = cue_check(out, "gaze");
  EXPECT_EQ(r.max_diff_px, 0.0);
  EXPECT_EQ(r.presence_mismatch, 0);
}

TEST(Export, OnlineCuePathMatchesTheExportExactly) {
  Exported x;
  for (const std::string cue : {"random", "kalman-future", "current"}) {
    x.run(cue, cue, 5);
    const CueCheckResult r = cue_check(x.tmp.path / cue, cue);
    EXPECT_EQ(r.frames, 24) << cue;
    EXPECT_EQ(r.max_diff_px, 0.0) << cue;
    EXPECT_EQ(r.presence_mismatch, 0) << cue;
    if (cue == "random") {
      EXPECT_EQ(r.with_cue, 24);
    }
    EXPECT_NO_THROW(io::LeRobotDataset::open(x.tmp.path / cue));
  }
  // The check can fail: a different seed gives different random points.
  const CueSidecar a = read_cue_sidecar(x.tmp.path / "random");
  x.run("random", "random2", 6);
  const CueSidecar b = read_cue_sidecar(x.tmp.path / "random2");
  EXPECT_NE(a.points[0][0]->x, b.points[0][0]->x);
}

TEST(Export, NoneCueLeavesFramesUnmarked) {
  Exported x;
  const ExportSummary s = x.run("none", "none");
  EXPECT_EQ(s.drawn, 0);
  const auto dst = io::LeRobotDataset::open(x.tmp.path / "none");
  const ImageRGB8 b = dst.read_frame(0, "observation.images.cam_high", 2);
  EXPECT_LT(cyan_pixels_near(b, x.truth[0].gaze_raw[2], 12), 3);
}

// Any input format to any output format: the crosshair on the head frames, every other camera's
// frames and every column kept, the per-episode head stats recomputed in the output's layout.
TEST(Export, ConvertsBetweenV30AndV21) {
  TempDir tmp;
  const auto truth = write_tiny_dataset(tmp.path / "v3", 2, 12, 224, 21, true);
  write_tiny_dataset(tmp.path / "v21", 2, 12, 224, 21, true, "v2.1");
  const std::string head = "observation.images.cam_high", wrist = "observation.images.cam_left_wrist";
  struct Case {
    std::string in, format;
  };
  for (const Case& c : {Case{"v3", "v2.1"}, Case{"v21", "v2.1"}, Case{"v21", "v3.0"}, Case{"v3", "v3.0"}}) {
    const std::string name = c.in + "_to_" + c.format;
    ExportOptions o;
    o.in = tmp.path / c.in;
    o.out = tmp.path / name;
    o.format = c.format;
    const ExportSummary s = export_dataset(o);
    EXPECT_EQ(s.frames, 24) << name;
    EXPECT_EQ(s.drawn, 20) << name;
    EXPECT_FALSE(fs::exists(tmp.path / ("." + name + ".convert"))) << name;
    const auto src = io::LeRobotDataset::open(o.in);
    const auto dst = io::LeRobotDataset::open(o.out);
    EXPECT_EQ(dst.codebase_version(), c.format) << name;
    EXPECT_EQ(s.videos_encoded, c.format == "v2.1" ? 2 : 1) << name;  // v2.1: one head MP4 per episode
    for (int e = 0; e < 2; ++e) {
      const auto ca = src.read_columns(e), cb = dst.read_columns(e);
      for (const auto& [col, v] : ca) EXPECT_EQ(v.values, cb.at(col).values) << name << " " << col;
      for (int i : {2, 3, 9}) {
        const Vec2 g = truth[e].gaze_raw[i];
        const ImageRGB8 b = dst.read_frame(e, head, i);
        if (truth[e].gaze_valid[i]) {
          EXPECT_GT(cyan_pixels_near(b, g, 12), 15) << name << " " << e << " " << i;
        } else {
          EXPECT_LT(cyan_pixels_near(b, g, 12), 3) << name;
        }
        double diff = 0;
        const ImageRGB8 wa = src.read_frame(e, wrist, i), wb = dst.read_frame(e, wrist, i);
        for (std::size_t k = 0; k < wa.data.size(); ++k) diff += std::abs(int(wa.data[k]) - int(wb.data[k]));
        EXPECT_LT(diff / wa.data.size(), 2.0) << name << " wrist frame untouched";
      }
      EXPECT_NE(src.episode_stats(e)[head]["mean"], dst.episode_stats(e)[head]["mean"]) << name;
      EXPECT_EQ(src.episode_stats(e)[wrist]["mean"], dst.episode_stats(e)[wrist]["mean"]) << name;
      EXPECT_EQ(src.episode_stats(e)["observation.state"]["max"],
                dst.episode_stats(e)["observation.state"]["max"])
          << name;
    }
    const CueCheckResult r = cue_check(o.out, "gaze");
    EXPECT_EQ(r.max_diff_px, 0.0) << name;
    EXPECT_EQ(r.presence_mismatch, 0) << name;
  }
}

TEST(Export, AuxTargetsAddAGazeHeatmapPerFrame) {
  TempDir tmp;
  const auto truth = write_tiny_dataset(tmp.path / "in", 2, 12, 224, 21, true);
  for (const std::string format : {"v3.0", "v2.1"}) {
    ExportOptions o;
    o.in = tmp.path / "in";
    o.out = tmp.path / ("aux" + format);
    o.format = format;
    o.aux_grid = 16;
    o.aux_sigma = 1.0;
    export_dataset(o);
    const auto src = io::LeRobotDataset::open(o.in);
    const auto dst = io::LeRobotDataset::open(o.out);
    ASSERT_TRUE(dst.has_feature("observation.gaze_heatmap")) << format;
    EXPECT_EQ(dst.features()["observation.gaze_heatmap"]["shape"], nlohmann::json::array({256}));
    for (int e = 0; e < 2; ++e) {
      const io::Column hm = dst.read_column(e, "observation.gaze_heatmap");
      const io::Column gz = src.read_column(e, "observation.gaze");
      ASSERT_EQ(hm.dim, 256);
      for (int t = 0; t < 12; ++t) {
        double sum = 0;
        int best = 0;
        for (int k = 0; k < 256; ++k) {
          sum += hm.at(t, k);
          if (hm.at(t, k) > hm.at(t, best)) best = k;
        }
        if (!truth[e].gaze_valid[t]) {
          EXPECT_EQ(sum, 0.0) << format << " " << e << " " << t;
          continue;
        }
        EXPECT_NEAR(sum, 1.0, 1e-5);
        // The peak is the patch holding the gaze (224 px / 16 = 14 px patches), row-major.
        const int col = static_cast<int>(gz.at(t, 0) / 14.0), row = static_cast<int>(gz.at(t, 1) / 14.0);
        EXPECT_EQ(best, row * 16 + col) << format << " " << e << " " << t;
        const std::vector<float> expect = gaze_heatmap(Vec2{gz.at(t, 0), gz.at(t, 1)}, 224, 224, 16, 1.0);
        for (int k = 0; k < 256; ++k) EXPECT_FLOAT_EQ(static_cast<float>(hm.at(t, k)), expect[k]);
      }
      const auto ca = src.read_columns(e), cb = dst.read_columns(e);
      for (const auto& [name, col] : ca) EXPECT_EQ(col.values, cb.at(name).values) << name;
    }
    EXPECT_TRUE(dst.episode_stats(0).contains("observation.gaze_heatmap"));
  }
  ExportOptions bad;
  bad.in = tmp.path / "in";
  bad.out = tmp.path / "bad";
  bad.aux_grid = 16;
  bad.aux_sigma = 0;
  EXPECT_THROW(export_dataset(bad), UserError);
  EXPECT_FALSE(fs::exists(tmp.path / "bad"));
}

TEST(Export, BadInputLeavesNoOutput) {
  Exported x;
  ExportOptions o;
  o.in = x.tmp.path / "in";
  o.out = x.tmp.path / "out";
  o.head_key = "observation.images.nope";
  EXPECT_THROW(export_dataset(o), UserError);
  o.head_key.clear();
  o.cue = "predicted";
  EXPECT_THROW(export_dataset(o), UserError);
  EXPECT_FALSE(fs::exists(o.out));
  EXPECT_EQ(temporaries_of(o.out), 0);
  fs::create_directories(o.out);
  o.cue = "gaze";
  EXPECT_THROW(export_dataset(o), UserError);  // never overwrites
}

}  // namespace
}  // namespace gp::prompt
