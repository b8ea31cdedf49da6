#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "analysis/cues.h"
#include "core/error.h"
#include "core/files.h"

namespace gp::analysis {
namespace {

namespace fs = std::filesystem;

struct Files {
  fs::path dir = fs::temp_directory_path() / ("gp_cues_test_" + std::to_string(::getpid()));
  fs::path cues = dir / "cues.csv";
  fs::path rollouts = dir / "rollouts.csv";
  Files() { fs::create_directories(dir); }
  ~Files() { fs::remove_all(dir); }
};

// The operator's gaze moves 2 px per step along x; the drawn cue is where the gaze was 3 steps
// before, plus an offset of `off` px along y (0 for the successes, 10 and 20 for the failures).
std::string cue_rows(const std::string& method, int episode, double off, int steps) {
  std::string s;
  for (int i = 0; i < steps; ++i) {
    const double gx = 2.0 * i, cx = 2.0 * std::max(0, i - 3);
    s += method + ",t6," + std::to_string(episode) + "," + std::to_string(i) + "," + std::to_string(cx) +
         "," + std::to_string(50.0 + off) + "," + std::to_string(gx) + ",50,1\n";
  }
  return s;
}

const char* kCueHeader = "method,task,episode,step,cue_x,cue_y,operator_x,operator_y,operator_valid\n";

TEST(Cues, ErrorCurveLagAndSuccessSeparation) {
  Files f;
  gp::write_text_atomic(f.rollouts,
                        "method,task,episode,seed,success,error\n"
                        "gaze-prompt,t6,0,11,1,\ngaze-prompt,t6,1,12,1,\ngaze-prompt,t6,2,13,0,\n"
                        "gaze-prompt,t6,3,14,0,\nvanilla,t6,0,11,1,\ngaze-prompt,t6,4,15,0,server gone\n");
  std::string cues = kCueHeader;
  cues += cue_rows("gaze-prompt", 0, 0.0, 40) + cue_rows("gaze-prompt", 1, 0.0, 40) +
          cue_rows("gaze-prompt", 2, 10.0, 40) + cue_rows("gaze-prompt", 3, 20.0, 40);
  // Unmeasured requests (no cue; no operator sample) and one measured late, past the window.
  cues += "gaze-prompt,t6,0,40,,,80,50,1\ngaze-prompt,t6,0,41,80,50,,,0\ngaze-prompt,t6,0,55,80,50,80,50,1\n";
  cues += "vanilla,t6,0,0,,,0,50,1\n";
  cues += cue_rows("gaze-prompt", 4, 90.0, 40);  // an episode that ended in an error: not counted
  gp::write_text_atomic(f.cues, cues);
  CueOptions o;
  o.head_width = 216;  // 2160 / 216: one head px is 10 units
  o.window_first = 5;
  o.window_end = 40;
  o.max_lag = 6;
  const auto rows = summarize_cues(f.cues, f.rollouts, o);
  ASSERT_EQ(rows.size(), 1u);  // vanilla drew no cue
  const CueRow& r = rows[0];
  EXPECT_EQ(r.method, "gaze-prompt");
  EXPECT_EQ(r.episodes, 4);
  EXPECT_EQ(r.successes, 2);
  EXPECT_EQ(r.requests, 163);
  EXPECT_EQ(r.measured, 161);
  // From step 3 on the cue trails by 6 px: 60 units for a success.
  EXPECT_DOUBLE_EQ(r.median_error_success, 60.0);
  // The failures' 80: episode 2's all below episode 3's; the median lies between them.
  EXPECT_NEAR(r.median_error_failure, 10.0 * (std::hypot(6.0, 10.0) + 20.0) / 2.0, 1e-9);
  // The cue is where the gaze was 3 steps before: the best lag is -3, where the successes'
  // error vanishes and the failures' is their offset alone (median over 10 and 20 px).
  EXPECT_EQ(r.best_lag, -3);
  EXPECT_DOUBLE_EQ(r.error_best_lag, 50.0);
  EXPECT_EQ(r.window_episodes, 4);
  EXPECT_DOUBLE_EQ(r.auc, 1.0);
  EXPECT_GT(r.p_mann_whitney, 0.0);
  EXPECT_LT(r.p_mann_whitney, 1.0);
  ASSERT_EQ(r.terciles.size(), 3u);
  EXPECT_EQ(r.terciles[0].episodes + r.terciles[1].episodes + r.terciles[2].episodes, 4);
  EXPECT_EQ(r.terciles[0].successes, 1);
  EXPECT_EQ(r.terciles[2].successes, 0);
  ASSERT_EQ(r.bins.size(), 5u);
  EXPECT_EQ(r.bins[4].first_step, 50);  // steps 40 and 41 measure nothing: no bin
  EXPECT_EQ(r.bins[4].n_success, 1);
  EXPECT_EQ(r.bins[4].n_failure, 0);
  EXPECT_TRUE(std::isnan(r.bins[4].median_failure));
  EXPECT_EQ(r.bins[1].n_failure, 20);
  const std::string text = format_cues(rows, o);
  EXPECT_NE(text.find("gaze-prompt t6 4 2 161/163"), std::string::npos) << text;
  const auto j = to_json(rows, o);
  EXPECT_EQ(j[0]["window"], "5:40");
  EXPECT_TRUE(j[0]["bins"][4]["median_failure"].is_null());
}

TEST(Cues, BadInputNamesTheFileRowAndField) {
  Files f;
  gp::write_text_atomic(f.rollouts, "method,task,episode,success\ngaze-prompt,t6,0,1\n");
  auto expect_error = [&](const std::string& cues, const std::string& needle, const CueOptions& o = {}) {
    gp::write_text_atomic(f.cues, cues);
    try {
      summarize_cues(f.cues, f.rollouts, o);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const UserError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const std::string h = kCueHeader;
  expect_error(h + "gaze-prompt,t6,1,0,1,1,1,1,1\n", "episode 1 has no row in " + f.rollouts.string());
  expect_error(h + "gaze-prompt,t6,0,0,left,1,1,1,1\n", f.cues.string() + ": row 1: 'cue_x' is 'left'");
  expect_error(h + "gaze-prompt,t6,0,-2,1,1,1,1,1\n", "'step' is '-2'");
  expect_error(h + "gaze-prompt,t6,0,0,1,1,1,1,yes\n", "'operator_valid' is 'yes'");
  expect_error("method,task,episode,step\ngaze-prompt,t6,0,0\n", "no column 'cue_x'");
  CueOptions bad;
  bad.window_first = 10;
  bad.window_end = 5;
  expect_error(h, "window 10:5", bad);
  gp::write_text_atomic(f.rollouts, "method,task,episode,success\ngaze-prompt,t6,0,maybe\n");
  expect_error(h, f.rollouts.string() + ": row 1: 'success' is 'maybe'");
}

}  // namespace
}  // namespace gp::analysis
