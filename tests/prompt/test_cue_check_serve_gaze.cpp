// The offline/online equivalence of the predicted-gaze cue through the real serve proxy
// (prompt/cue_check_serve.h): a tiny-encoder predictor trained here (`gazeprompt train`, one
// epoch on a 4-episode tiny dataset) is served with the background worker; every served point
// equals the same run stepped in-process over the same frames one request later, and serve
// drew exactly the renderer's crosshair there. (Own test binary: the training takes ~25-50 s.)
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "prompt/cue_check_serve.h"
#include "prompt/export.h"
#include "support/prerequisite.h"
#include "test_support.h"

namespace gp::prompt {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;
using testing::write_tiny_dataset;

constexpr int kEpisodes = 2, kFrames = 20, kSize = 224, kCompared = 11;

struct Fixture {
  TempDir tmp;
  Fixture() { write_tiny_dataset(tmp.path / "in", kEpisodes, kFrames, kSize, 5); }
  fs::path exported(const std::string& cue) {
    const fs::path out = tmp.path / cue;
    ExportOptions o;
    o.in = tmp.path / "in";
    o.out = out;
    o.cue = cue;
    export_dataset(o);
    return out;
  }
};

TEST(CueCheckServe, PredictedGazeThroughServe) {
  const char* bin = std::getenv("GP_BIN_DIR");
  GP_REQUIRE(bin != nullptr, "GP_BIN_DIR with the gazeprompt binary (to train a tiny predictor)");
  Fixture f;
  const fs::path run = f.tmp.path / "run", train = f.tmp.path / "train";
  write_tiny_dataset(train, 4, kFrames, kSize, 7);  // two episodes per task: a train/val split
  const std::string cmd = std::string(bin) + "/gazeprompt train --dataset " + train.string() + " --out " +
                          run.string() + " --encoder tiny --epochs 1 --batch 8 --warmup 1 > " +
                          (f.tmp.path / "train.log").string() + " 2>&1";
  GP_REQUIRE(std::system((std::string(bin) + "/gazeprompt train --help >/dev/null 2>&1").c_str()) == 0,
             "`gazeprompt train` in GP_BIN_DIR");
  ASSERT_EQ(std::system(cmd.c_str()), 0)
      << "training the tiny predictor failed: see " << (f.tmp.path / "train.log");
  ServeCueCheckOptions o;
  o.predictor_run = run.string();
  // Room for a tiny-encoder prediction per request on a busy 2-core machine (at 5 fps the suite's
  // parallel load made the worker drop frames: stale points).
  o.fps = 2.5;
  o.max_frames = kCompared + 1;
  const ServeCueCheckResult r = serve_cue_check(f.exported("gaze"), o);
  std::printf("gaze           compared %lld online %lld stale %lld mismatch %lld max diff %.4g px\n",
              static_cast<long long>(r.compared), static_cast<long long>(r.online_cues),
              static_cast<long long>(r.stale), static_cast<long long>(r.point_mismatch), r.max_point_diff_px);
  EXPECT_EQ(r.compared, kEpisodes * kCompared);
  EXPECT_EQ(r.first_request_cues, 0);
  EXPECT_EQ(r.presence_mismatch, 0);
  EXPECT_EQ(r.stale, 0) << "frames dropped by the worker (prediction slower than the pacing)";
  EXPECT_EQ(r.online_cues, r.compared);
  EXPECT_EQ(r.max_outside_diff, 0);
  EXPECT_LT(r.max_point_diff_px, 1e-3);
  EXPECT_EQ(r.point_mismatch, 0);
  EXPECT_EQ(r.rendered_compared, r.compared);
  EXPECT_EQ(r.max_render_diff, 0);
  EXPECT_EQ(r.crosshairs_located, r.compared);
}

}  // namespace
}  // namespace gp::prompt
