#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <tuple>

#include "analysis/closures.h"
#include "analysis/rollouts.h"
#include "core/error.h"
#include "core/files.h"

namespace gp::analysis {
namespace {

// n rollouts of `method` on `task`, the first `successes` of them successful.
void emit(std::ostringstream& csv, const std::string& method, const std::string& task, int successes, int n) {
  for (int i = 0; i < n; ++i) csv << method << "," << task << "," << (i < successes ? 1 : 0) << "\n";
}

// tab:main_results, 50 rollouts per cell: successes of vanilla, aux-loss, gaze-prompt.
const std::map<std::string, std::array<int, 3>> kMain = {{"T1", {19, 30, 36}}, {"T2", {15, 22, 26}},
                                                         {"T3", {8, 4, 22}},   {"T4", {21, 10, 22}},
                                                         {"T5", {9, 22, 36}},  {"T6", {7, 12, 26}}};

RolloutTables main_tables() {
  std::ostringstream csv;
  csv << "method,task,success\n";
  for (const auto& [task, s] : kMain) {
    emit(csv, "vanilla", task, s[0], 50);
    emit(csv, "aux-loss", task, s[1], 50);
    emit(csv, "gaze-prompt", task, s[2], 50);
  }
  return summarize_rollouts(parse_rollouts_csv(csv.str(), "main.csv"), std::string("vanilla"));
}

const Comparison& find(const RolloutTables& t, const std::string& method, const std::string& task) {
  for (const auto& c : t.comparisons) {
    if (c.method == method && c.task == task) return c;
  }
  throw std::runtime_error("no comparison " + method + "/" + task);
}

TEST(Rollouts, ReproducesMainResultsTable) {
  const RolloutTables t = main_tables();
  ASSERT_EQ(t.methods, (std::vector<std::string>{"vanilla", "aux-loss", "gaze-prompt"}));
  // Deltas in points and Delta_norm (gaze-prompt over vanilla) as printed in the table.
  const std::map<std::string, std::pair<double, long>> expected = {{"T1", {34, 55}}, {"T2", {22, 31}},
                                                                   {"T3", {28, 33}}, {"T4", {2, 3}},
                                                                   {"T5", {54, 66}}, {"T6", {38, 44}}};
  int significant = 0;
  for (const auto& [task, e] : expected) {
    const Comparison& c = find(t, "gaze-prompt", task);
    EXPECT_NEAR(c.delta_pts, e.first, 1e-9) << task;
    EXPECT_EQ(std::lround(c.headroom_gain), e.second) << task;
    if (c.p_fisher < 0.05) ++significant;
    if (task == "T4") {
      EXPECT_GT(c.p_fisher, 0.05);  // the exception in the paper
    }
  }
  EXPECT_EQ(significant, 5);  // "significant on five of the six tasks, with T4 as the exception"
  // Aux-loss deltas: +22 +14 -8 -22 +26 +10.
  EXPECT_NEAR(find(t, "aux-loss", "T3").delta_pts, -8, 1e-9);
  EXPECT_NEAR(find(t, "aux-loss", "T4").delta_pts, -22, 1e-9);
  // Average row: 26.3 / 33.3 / 56.0, +7.0 and +29.7 points.
  std::map<std::string, double> pooled;
  for (const auto& r : t.rates) {
    if (r.task == kPooledTask) pooled[r.method] = r.rate;
  }
  EXPECT_NEAR(pooled["vanilla"], 26.3, 0.05);
  EXPECT_NEAR(pooled["aux-loss"], 33.3, 0.05);
  EXPECT_NEAR(pooled["gaze-prompt"], 56.0, 0.05);
  EXPECT_NEAR(find(t, "gaze-prompt", kPooledTask).delta_pts, 29.7, 0.05);
  EXPECT_NEAR(find(t, "aux-loss", kPooledTask).delta_pts, 7.0, 0.05);
}

TEST(Rollouts, ReproducesCueAblationIntervalsAndPValue) {
  std::ostringstream csv;
  csv << "task,method,success\n";  // column order from the header
  const std::vector<std::tuple<std::string, int, double, double>> rows = {{"gaze", 26, 38.5, 65.2},
                                                                          {"kalman", 19, 25.9, 51.8},
                                                                          {"current", 6, 5.6, 23.8},
                                                                          {"random", 5, 4.3, 21.4},
                                                                          {"none", 7, 7.0, 26.2}};
  for (const auto& [m, s, lo, hi] : rows) {
    for (int i = 0; i < 50; ++i) csv << "T6," << m << "," << (i < s ? 1 : 0) << "\n";
  }
  const auto t = summarize_rollouts(parse_rollouts_csv(csv.str(), "abl.csv"), std::string("current"));
  ASSERT_EQ(t.rates.size(), 5u);  // one task: no pooled row
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(t.rates[i].method, std::get<0>(rows[i]));
    EXPECT_NEAR(t.rates[i].wilson_low, std::get<2>(rows[i]), 0.05);
    EXPECT_NEAR(t.rates[i].wilson_high, std::get<3>(rows[i]), 0.05);
  }
  EXPECT_NEAR(find(t, "kalman", "T6").p_fisher, 0.005, 0.0005);  // sec:result:ablation
  EXPECT_GT(find(t, "random", "T6").p_fisher, 0.05);
}

TEST(Rollouts, ReproducesRobustnessPValues) {
  std::ostringstream csv;
  csv << "method,task,success\n";
  emit(csv, "vanilla", "distractors", 20, 50);
  emit(csv, "gaze-prompt", "distractors", 34, 50);
  emit(csv, "vanilla", "no-backdrop", 11, 50);
  emit(csv, "gaze-prompt", "no-backdrop", 33, 50);
  const auto t = summarize_rollouts(parse_rollouts_csv(csv.str(), "rob.csv"), std::string("vanilla"));
  EXPECT_NEAR(find(t, "gaze-prompt", "distractors").p_fisher, 0.009, 0.0005);
  EXPECT_NEAR(find(t, "gaze-prompt", "no-backdrop").p_fisher, 2e-5, 0.5e-5);
  const auto j = to_json(t);
  ASSERT_TRUE(j.contains("rates") && j.contains("comparisons"));
  EXPECT_EQ(j["rates"][0]["method"], "vanilla");
  EXPECT_EQ(j["rates"][0]["successes"], 20);
  EXPECT_DOUBLE_EQ(j["rates"][0]["rate"].get<double>(), 40.0);
  EXPECT_EQ(j["rates"][2]["task"], kPooledTask);
  EXPECT_EQ(j["rates"][2]["n"], 100);
}

TEST(Rollouts, StageCurvesReproduceFoldTowel) {
  // fig:stagewise (a), vanilla: 90 70 62 62 52 42 % over 50 rollouts reach stages 1..6.
  // Highest stage reached: 0 x5, 1 x10, 2 x4, 3 x0, 4 x5, 5 x5, 6 x21.
  std::ostringstream csv;
  csv << "method,task,success,stage\n";
  const int counts[7] = {5, 10, 4, 0, 5, 5, 21};
  for (int stage = 0; stage <= 6; ++stage) {
    for (int i = 0; i < counts[stage]; ++i)
      csv << "vanilla,T4," << (stage == 6 ? 1 : 0) << "," << stage << "\n";
  }
  const auto t = summarize_rollouts(parse_rollouts_csv(csv.str(), "t4.csv"), std::nullopt);
  ASSERT_EQ(t.stages.size(), 1u);
  EXPECT_EQ(t.stages[0].reached_pct, (std::vector<double>{90, 70, 62, 62, 52, 42}));
  EXPECT_NEAR(t.stages[0].mean_stage, (10 + 8 + 20 + 25 + 126) / 50.0, 1e-12);
  EXPECT_TRUE(t.comparisons.empty());
  EXPECT_NE(format_tables(t).find("90 70 62 62 52 42"), std::string::npos);
}

void expect_error(const std::string& csv, const std::string& fragment) {
  try {
    parse_rollouts_csv(csv, "bad.csv");
    ADD_FAILURE() << "no error for: " << csv;
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(Rollouts, BadCsvNamesLineAndColumn) {
  expect_error("method,task,success\nv,T1,1\nv,T1,yes\n",
               "bad.csv:3: column 'success' (column 3) must be 0 or 1, got 'yes'");
  expect_error("method,task\nv,T1\n", "bad.csv:1: header lacks column 'success'");
  expect_error("method,task,success,colour\n", "unknown column 'colour'");
  expect_error("method,task,success\nv,\"T1,1\n", "bad.csv:2: unterminated quoted field");
  expect_error("method,task,success\nv,T1\n", "bad.csv:2: expected 3 columns, got 2");
  expect_error("method,task,success,stage\nv,T1,1,-2\n",
               "bad.csv:2: column 'stage' (column 4) must be an integer in [0, 1000]");
  // Found by fuzz_rollouts: a huge stage made the stage curve allocate without bound.
  expect_error("method,task,success,stage\nv,T1,1,80000000000000\n",
               "bad.csv:2: column 'stage' (column 4) must be an integer in [0, 1000], got '80000000000000'");
  expect_error("method,task,success,stage\nv,T1,1,2x\n", "got '2x'");
  expect_error("method,task,success\n,T1,1\n", "bad.csv:2: column 'method' (column 1) is empty");
  expect_error("", "empty file");
  expect_error("method,task,success\n", "no rollouts");
  const auto ok = parse_rollouts_csv("# comment\nmethod,task,success\n\nv,T1,1\n", "ok.csv");
  EXPECT_EQ(ok.size(), 1u);
  EXPECT_THROW(summarize_rollouts(ok, std::string("nope")), UserError);
}

TEST(Rollouts, ReadsTheRolloutCommandsFileAsItIs) {
  // gazeprompt rollout's header: informational columns are ignored, a quoted instruction may
  // hold commas, and an episode with an error is left out of every count.
  const std::string csv =
      "method,task,episode,seed,instruction,success,progress,stage,steps,seconds,error\n"
      "expert,t3,0,123,\"bus the table: place dishes, bowls, and cups\",1,1.0000,7,540,3.2,\n"
      "expert,t3,1,124,\"say \"\"hi\"\"\",0,0.5000,3,1110,6.0,\n"
      "expert,t3,2,125,x,,,,0,0.1,\"ws://h:1: cannot connect, refused (step 0)\"\n";
  const auto rows = parse_rollouts_csv(csv, "rollouts.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_TRUE(rows[0].success);
  EXPECT_EQ(rows[0].stage, 7);
  EXPECT_FALSE(rows[1].success);
  const CsvTable t = parse_csv_table(csv, "rollouts.csv");
  ASSERT_EQ(t.rows.size(), 3u);
  EXPECT_EQ(t.rows[0][4], "bus the table: place dishes, bowls, and cups");
  EXPECT_EQ(t.rows[1][4], "say \"hi\"");
  EXPECT_EQ(t.rows[2][10], "ws://h:1: cannot connect, refused (step 0)");
  EXPECT_EQ(csv_field("a, b"), "\"a, b\"");
  EXPECT_EQ(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(csv_field("plain"), "plain");
}

TEST(Closures, SummaryCountsTakesAndMeasuresTheMisses) {
  const auto path = std::filesystem::temp_directory_path() / "gp_closures_test.csv";
  gp::write_text_atomic(path,
                        "method,task,episode,arm,step,took,nearest,dxy_m,dz_m\n"
                        "policy,t5,0,0,40,roll,roll,0.0100,0.0050\n"
                        "policy,t5,0,0,90,,roll,0.2000,0.0600\n"
                        "policy,t5,1,1,35,,roll,0.0300,0.0200\n"
                        "policy,t5,2,1,35,,roll,0.1200,-0.0100\n"
                        "policy,t6,0,0,50,,,0.0000,0.0000\n"
                        "expert,t5,0,0,41,roll,roll,0.0050,0.0010\n");
  const auto rows = summarize_closures(path);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].method, "policy");
  EXPECT_EQ(rows[0].task, "t5");
  EXPECT_EQ(rows[0].episodes, 3);
  EXPECT_EQ(rows[0].closures, 4);
  EXPECT_EQ(rows[0].took, 1);
  EXPECT_EQ(rows[0].misses, 3);
  EXPECT_DOUBLE_EQ(rows[0].median_miss_xy_cm, 12.0);
  EXPECT_DOUBLE_EQ(rows[0].median_miss_z_cm, 2.0);
  EXPECT_EQ(rows[0].near_misses, 1);
  EXPECT_EQ(rows[0].far_misses, 2);
  // A closure with nothing to reach (the ball lost) counts as a closure, not as a miss.
  EXPECT_EQ(rows[1].task, "t6");
  EXPECT_EQ(rows[1].closures, 1);
  EXPECT_EQ(rows[1].misses, 0);
  EXPECT_EQ(rows[2].method, "expert");
  EXPECT_EQ(rows[2].took, 1);
  EXPECT_NE(format_closures(rows).find("policy t5 4 25 3 12.0 2.0 33 67"), std::string::npos)
      << format_closures(rows);
  gp::write_text_atomic(
      path, "method,task,episode,arm,step,took,nearest,dxy_m,dz_m\npolicy,t5,0,0,1,,roll,far,0\n");
  try {
    summarize_closures(path);
    ADD_FAILURE() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("'dxy_m' is 'far'"), std::string::npos) << e.what();
  }
  gp::write_text_atomic(path, "method,task,episode\npolicy,t5,0\n");
  EXPECT_THROW(summarize_closures(path), UserError);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace gp::analysis
