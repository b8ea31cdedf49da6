#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "analysis/report.h"
#include "core/error.h"
#include "core/files.h"
#include "io/png.h"
#include "report_fixture.h"
#include "support/prerequisite.h"

namespace gp::analysis {
namespace {
namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream b;
  b << in.rdbuf();
  return b.str();
}

std::string run_capture(const std::string& cmd) {
  std::string out;
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) return out;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
  pclose(f);
  return out;
}

class Report : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("gp_report_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    testing::write_run_fixture(dir_ / "run");
    testing::write_rollouts_fixture(dir_ / "rollouts.csv");
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(Report, Base64AndPngSize) {
  EXPECT_EQ(base64_encode(""), "");
  EXPECT_EQ(base64_encode("f"), "Zg==");
  EXPECT_EQ(base64_encode("fo"), "Zm8=");
  EXPECT_EQ(base64_encode("foobar"), "Zm9vYmFy");
  ImageRGB8 im(7, 3);
  const std::vector<std::uint8_t> png = io::encode_png(im.view());
  EXPECT_EQ(png_size(std::string(png.begin(), png.end()), "x"), (std::pair<int, int>{7, 3}));
  EXPECT_THROW(png_size("GIF89a...........................", "x.gif"), UserError);
}

TEST_F(Report, NamesTheSplitAndAlphaTheEvaluationUsed) {
  auto eval = nlohmann::json::parse(std::ifstream(dir_ / "run" / "eval.json"));
  eval["split"] = "test";
  eval["ema_alpha"] = 0.7;
  std::ofstream(dir_ / "run" / "eval.json") << eval.dump();
  ReportInputs in;
  in.run = dir_ / "run";
  const std::string html = render_report(in);
  EXPECT_NE(html.find("Scored on the run's held-out test episodes, readout EMA alpha 0.70."),
            std::string::npos);
  EXPECT_NE(html.find("by predictor confidence (held-out test frames)"), std::string::npos);
}

TEST_F(Report, SelfContainedWithEverySection) {
  ReportInputs in;
  in.run = dir_ / "run";
  in.dataset_label = "fixture";
  in.leads = testing::lead_fixture();
  in.rollouts = summarize_rollouts(read_rollouts_csv(dir_ / "rollouts.csv"), std::string("vanilla"));
  const std::string html = render_report(in);
  for (const char* id : {"plot-loss", "plot-step-loss", "plot-error", "plot-confidence", "plot-sigma",
                         "plot-anticipation-movement", "plot-anticipation-grasp", "plot-anticipation-release",
                         "plot-rollouts", "plot-stages-0"}) {
    EXPECT_NE(html.find(std::string("id=\"") + id + "\""), std::string::npos) << id;
  }
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("http://www.w3.org/2000/svg\" class"), std::string::npos);
  for (const char* external : {"src=\"http", "href=\"http", "url(http", "@import"}) {
    EXPECT_EQ(html.find(external), std::string::npos) << external;
  }
  EXPECT_NE(html.find("data:image/png;base64,"), std::string::npos);
  EXPECT_NE(html.find("class=\"gaze-true\""), std::string::npos);
  // The fixture's eval.json names no split (as before the test split existed): validation.
  EXPECT_NE(html.find("Scored on the run's validation episodes."), std::string::npos);
  EXPECT_NE(html.find("by predictor confidence (validation frames)"), std::string::npos);
  EXPECT_NE(html.find("class=\"gaze-pred\""), std::string::npos);
  EXPECT_NE(html.find("72.0 [58.3, 82.5]"), std::string::npos);  // T1 gaze-prompt cell
  // Empty confidence bins are left out; the others are drawn with their frame counts.
  EXPECT_EQ(html.find("0.0-0.1: "), std::string::npos);
  EXPECT_NE(html.find("0.2-0.3: 200, 0.3-0.4: 300"), std::string::npos);
}

// sweep-sigma's own file ({"rows": [...]}) is found next to one of its runs, in the sweep
// directory given explicitly, and its sigmas and values are what the chart shows.
TEST_F(Report, SigmaSweepInSweepSigmaFormatIsFoundAndDrawn) {
  const fs::path sweep = dir_ / "sweep";
  fs::create_directories(sweep / "sigma_8");
  fs::remove(dir_ / "run" / "sigma_sweep.json");
  fs::copy(dir_ / "run", sweep / "sigma_8",
           fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  nlohmann::json rows = nlohmann::json::array();
  rows.push_back({{"sigma", 8.0}, {"tasks", {{"t5", 123.5}, {"t6", 150.0}}}, {"mean", 136.75}});
  rows.push_back({{"sigma", 3.0}, {"tasks", {{"t5", 201.0}, {"t6", 180.0}}}, {"mean", 190.5}});
  const nlohmann::json table = {
      {"sigmas", {8.0, 3.0}}, {"columns", {"t6", "t5"}}, {"rows", rows}, {"best_sigma", 8.0}};
  std::ofstream(sweep / "sigma_sweep.json") << table.dump();
  ReportInputs in;
  in.run = dir_ / "run";
  EXPECT_EQ(render_report(in).find("id=\"plot-sigma\""), std::string::npos);  // no sweep for this run
  for (int how = 0; how < 3; ++how) {
    ReportInputs r;
    if (how == 0) r.run = sweep / "sigma_8";
    if (how == 1) r.sigma_sweep = sweep;
    if (how == 2) r.sigma_sweep = sweep / "sigma_sweep.json";
    const std::string html = render_report(r);
    const auto at = html.find("id=\"plot-sigma\"");
    ASSERT_NE(at, std::string::npos) << how;
    const std::string section = html.substr(at, html.find("</section>", at) - at);
    for (const char* label : {">t5<", ">t6<", ">mean<"})
      EXPECT_NE(section.find(label), std::string::npos) << label;
    EXPECT_NE(section.find(">3<"), std::string::npos) << "sigma 3 on the axis";
  }
  ReportInputs missing;
  missing.sigma_sweep = dir_ / "nowhere";
  EXPECT_THROW(render_report(missing), UserError);
  for (const char* bad :
       {R"({"sigmas": [8], "columns": []})", R"({"rows": [{"sigma": "8", "mean": 1}]})",
        R"({"rows": [{"sigma": 8}]})", R"({"rows": [{"sigma": 8, "mean": 1, "tasks": {"t1": "x"}}]})"}) {
    std::ofstream(sweep / "sigma_sweep.json") << bad;
    try {
      ReportInputs r;
      r.run = sweep / "sigma_8";
      render_report(r);
      ADD_FAILURE() << "no error for " << bad;
    } catch (const UserError& e) {
      EXPECT_NE(std::string(e.what()).find("sigma_sweep.json"), std::string::npos) << e.what();
    }
  }
}

TEST_F(Report, MalformedRunFilesNameTheField) {
  std::ofstream(dir_ / "run" / "eval.json") << R"({"tasks": {"t1": {"l2_2160": "big"}}})";
  ReportInputs in;
  in.run = dir_ / "run";
  try {
    render_report(in);
    ADD_FAILURE() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("eval.json: tasks.t1: field 'l2_2160'"), std::string::npos)
        << e.what();
  }
}

// The CLI writes the report; headless Chromium renders it with no console errors and the
// charts are in the rendered DOM. Skipped when no Chromium is installed (a failure under CI=true).
TEST_F(Report, RendersInHeadlessChromium) {
  const char* bin = std::getenv("GP_BIN_DIR");
  ASSERT_NE(bin, nullptr) << "GP_BIN_DIR not set";
  const fs::path cli_html = dir_ / "cli.html";
  const std::string cmd = std::string(bin) + "/gazeprompt report --run " + (dir_ / "run").string() +
                          " --rollouts " + (dir_ / "rollouts.csv").string() + " --baseline vanilla --out " +
                          cli_html.string() + " 2>&1";
  const std::string out = run_capture(cmd);
  ASSERT_TRUE(fs::exists(cli_html)) << out;
  EXPECT_NE(slurp(cli_html).find("id=\"plot-rollouts\""), std::string::npos);
  EXPECT_FALSE(fs::exists(cli_html.string() + ".tmp"));
  // Chromium renders the full report (every section, anticipation histograms included).
  ReportInputs in;
  in.run = dir_ / "run";
  in.dataset_label = "synthetic fixture";
  in.leads = testing::lead_fixture();
  in.rollouts = summarize_rollouts(read_rollouts_csv(dir_ / "rollouts.csv"), std::string("vanilla"));
  const fs::path html = dir_ / "report.html";
  write_text_atomic(html, render_report(in));
  GP_REQUIRE(std::system("command -v chromium >/dev/null 2>&1") == 0, "chromium on PATH");
  const std::string flags =
      " --headless --no-sandbox --disable-gpu --user-data-dir=" + (dir_ / "chrome").string() +
      " --enable-logging=stderr --v=0 ";
  const std::string dom = run_capture("chromium" + flags + "--dump-dom file://" + html.string() + " 2>" +
                                      (dir_ / "console.txt").string());
  const std::string console = slurp(dir_ / "console.txt");
  EXPECT_EQ(console.find("ERROR:CONSOLE"), std::string::npos) << console;
  EXPECT_EQ(console.find("Uncaught"), std::string::npos) << console;
  for (const char* id :
       {"plot-loss", "plot-error", "plot-sigma", "plot-rollouts", "plot-anticipation-grasp"}) {
    EXPECT_NE(dom.find(std::string("id=\"") + id + "\""), std::string::npos) << id;
  }
  EXPECT_NE(dom.find("<figure class=\"sample\">"), std::string::npos);
  if (const char* shot = std::getenv("GP_REPORT_SCREENSHOT")) {
    run_capture("chromium" + flags + "--hide-scrollbars --window-size=1360,4200 --screenshot=" +
                std::string(shot) + " file://" + html.string() + " 2>/dev/null");
  }
}

}  // namespace
}  // namespace gp::analysis
