// The files sweep-sigma writes are the files report reads: the sweep table built and written by
// the sweep's own code (sigma_sweep_table, write_sigma_sweep) renders as the report's sigma chart
// when the report is pointed at one of the sweep's runs or at the sweep folder. Fast; the full
// sweep -> report run is tests/train/test_sweep_report.py (slow).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "analysis/report.h"
#include "core/error.h"
#include "train/sweep.h"

namespace gp::train {
namespace {
namespace fs = std::filesystem;

TEST(SweepTable, WhatSweepSigmaWritesIsWhatReportDraws) {
  const fs::path out = fs::temp_directory_path() / ("gp_sweep_table_" + std::to_string(::getpid()));
  fs::remove_all(out);
  fs::create_directories(out / "sigma_8");
  nlohmann::json rows = nlohmann::json::array();
  rows.push_back({{"sigma", 16.0}, {"tasks", {{"t5", 120.0}, {"t6", 90.0}, {"x9", 70.0}}}, {"mean", 93.3}});
  rows.push_back({{"sigma", 8.0}, {"tasks", {{"t5", 150.0}, {"t6", 80.0}, {"x9", 75.0}}}, {"mean", 101.7}});
  const auto sweep = sigma_sweep_table(rows, "ds");
  EXPECT_EQ(sweep["columns"], nlohmann::json({"t6", "t5", "x9"}));  // tab:sigma order, then others
  EXPECT_EQ(sweep["best_sigma"], 16.0);
  EXPECT_EQ(sweep["sigmas"], nlohmann::json({16.0, 8.0}));
  write_sigma_sweep(out, sweep);
  const std::string md = sigma_table_markdown(sweep);  // best per column in bold
  EXPECT_NE(md.find("| 16 | 90.0 | **120.0** | **70.0** | **93.3** |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 8 | **80.0** | 150.0 | 75.0 | 101.7 |"), std::string::npos) << md;

  for (int how = 0; how < 2; ++how) {
    analysis::ReportInputs in;
    if (how == 0)
      in.run = out / "sigma_8";
    else
      in.sigma_sweep = out;
    const std::string html = analysis::render_report(in);
    const auto at = html.find("id=\"plot-sigma\"");
    ASSERT_NE(at, std::string::npos) << how;
    const std::string section = html.substr(at, html.find("</section>", at) - at);
    for (const char* label : {">t5<", ">t6<", ">x9<", ">mean<"})
      EXPECT_NE(section.find(label), std::string::npos) << label;
  }
  EXPECT_THROW(sigma_sweep_table(nlohmann::json::array(), "ds"), UserError);
  fs::remove_all(out);
}

}  // namespace
}  // namespace gp::train
