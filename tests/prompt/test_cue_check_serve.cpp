// The offline/online equivalence through the real serve proxy (prompt/cue_check_serve.h): the
// tiny dataset's orange disc is found by the colour-blob detector, every position cue is
// exported, then replayed through serve with the background worker; the served points are the
// exported points of the previous frame, and the crosshairs lie where the export drew them. The
// gaze cue with a trained predictor: test_cue_check_serve_gaze.cpp.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "core/error.h"
#include "prompt/cue_check_serve.h"
#include "prompt/export.h"
#include "test_support.h"

namespace gp::prompt {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;
using testing::write_tiny_dataset;

constexpr int kEpisodes = 2, kFrames = 20, kSize = 224;

struct Fixture {
  TempDir tmp;
  Fixture() { write_tiny_dataset(tmp.path / "in", kEpisodes, kFrames, kSize, 5); }
  fs::path exported(const std::string& cue) {
    const fs::path out = tmp.path / cue;
    if (!fs::exists(out)) {
      ExportOptions o;
      o.in = tmp.path / "in";
      o.out = out;
      o.cue = cue;
      o.seed = 40;
      export_dataset(o);
    }
    return out;
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void expect_equivalent(const ServeCueCheckResult& r, const std::string& cue) {
  SCOPED_TRACE(cue);
  EXPECT_EQ(r.lag, 1);
  EXPECT_EQ(r.episodes, kEpisodes);
  EXPECT_EQ(r.requests, kEpisodes * kFrames);
  EXPECT_EQ(r.compared, kEpisodes * (kFrames - 1));
  EXPECT_EQ(r.first_request_cues, 0) << "request 0 of an episode must carry no cue (lag 1)";
  EXPECT_EQ(r.presence_mismatch, 0);
  EXPECT_EQ(r.stale, 0);
  EXPECT_EQ(r.online_cues, r.offline_cues);
  EXPECT_EQ(r.max_outside_diff, 0) << "serve changed pixels outside the crosshair";
  EXPECT_EQ(r.max_render_diff, 0) << "serve's crosshair is not the renderer's at the offline point";
  if (cue == "none") {
    EXPECT_EQ(r.online_cues, 0);
    return;
  }
  // Cues were found: the disc is visible on every frame, so every compared request has one.
  EXPECT_EQ(r.online_cues, r.compared);
  EXPECT_EQ(r.crosshairs_located, r.online_cues);
  if (cue == "kalman-future") {
    // Its clock is the request arrival time (paced at the dataset's fps), not the dataset's
    // timestamps, so its velocity estimate sees the pacing jitter, which the 0.541 s horizon
    // amplifies (the disc moves up to 170 px/s): close on average, not exact.
    // (The paper measured 0.706 px.) Replayed on the client's send times it is within 2 px of
    // the export; on the arrival times the max depends on the machine's load (0.06-0.9 px on a
    // quiet machine, 4.6 px once under CI's parallel tests), so only its mean is held.
    EXPECT_LT(r.max_point_diff_client_clock_px, 2.0);
    EXPECT_LT(r.mean_point_diff_px, 1.0);
    EXPECT_GT(r.max_point_diff_px, 0.0);  // the dataset clock is not the serving clock
    EXPECT_LT(r.max_crosshair_shift_px, r.max_point_diff_px + 1.5);
  } else {
    // The exported crosshair went through the H.264 encoder: located within 1.5 px.
    EXPECT_LT(r.max_crosshair_shift_px, 1.5);
    EXPECT_EQ(r.point_mismatch, 0);
    EXPECT_EQ(r.max_point_diff_px, 0.0);
    EXPECT_EQ(r.rendered_compared, r.compared);
  }
}

TEST(CueCheckServe, PositionCuesThroughServeWithTheBackgroundWorker) {
  for (const std::string cue : {"current", "kalman-future", "random", "none"}) {
    const ServeCueCheckResult r = serve_cue_check(fixture().exported(cue));
    std::printf(
        "%-14s compared %lld online %lld stale %lld mismatch %lld max diff %.4g px (mean %.4g), "
        "client clock %.4g px, crosshair shift %.3f px\n",
        cue.c_str(), static_cast<long long>(r.compared), static_cast<long long>(r.online_cues),
        static_cast<long long>(r.stale), static_cast<long long>(r.point_mismatch), r.max_point_diff_px,
        r.mean_point_diff_px, r.max_point_diff_client_clock_px, r.max_crosshair_shift_px);
    expect_equivalent(r, cue);
  }
}

TEST(CueCheckServe, WithoutTheWorkerTheLagIsZero) {
  ServeCueCheckOptions o;
  o.background = false;
  const ServeCueCheckResult r = serve_cue_check(fixture().exported("current"), o);
  EXPECT_EQ(r.lag, 0);
  EXPECT_EQ(r.compared, kEpisodes * kFrames);
  EXPECT_EQ(r.point_mismatch, 0);
  EXPECT_EQ(r.max_point_diff_px, 0.0);
  EXPECT_EQ(r.online_cues, r.compared);
}

TEST(CueCheckServe, ItCanFail) {
  // The same export checked against another source (the disc moves elsewhere): served cues
  // are the other dataset's, so points and crosshairs disagree with the export.
  Fixture& f = fixture();
  const fs::path other = f.tmp.path / "other";
  if (!fs::exists(other)) write_tiny_dataset(other, kEpisodes, kFrames, kSize, 6);
  ServeCueCheckOptions o;
  o.source = other;
  const ServeCueCheckResult r = serve_cue_check(f.exported("current"), o);
  EXPECT_GT(r.point_mismatch, r.compared / 2);
  EXPECT_GT(r.max_crosshair_shift_px, 2.0);
  // A gaze export needs the predictor that is to be served.
  EXPECT_THROW(serve_cue_check(f.exported("gaze")), gp::UserError);
}

}  // namespace
}  // namespace gp::prompt
