// `gazeprompt benchmark --scale tiny` end to end: every stage, every condition through the real
// protocol (and the proxy where the condition has a cue), results.json, report; a second run
// skips every stage; a changed rollout count reruns only the rollout stages; concurrent rollout
// clients give the rows one client gives; --only runs a part and counts stages copied in.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "analysis/rollouts.h"
#include "app/benchmark.h"
#include "core/error.h"

namespace fs = std::filesystem;

namespace gp::app {
namespace {

TEST(Benchmark, TinyRunsResumesAndRerunsOnlyWhatChanged) {
  const fs::path out = fs::temp_directory_path() / ("gp_benchmark_" + std::to_string(::getpid()));
  fs::remove_all(out);
  std::vector<std::string> lines;
  BenchmarkOptions o;
  o.out = out;
  o.scale = "tiny";
  o.log = [&](const std::string& s) { lines.push_back(s); };
  const auto r = run_benchmark(o);
  ASSERT_TRUE(fs::exists(out / "results.json"));
  ASSERT_TRUE(fs::exists(out / "report.html"));
  ASSERT_TRUE(fs::exists(out / "results.md"));
  EXPECT_EQ(r["policy_augment_shift"], 0);
  EXPECT_EQ(r["policy_frame_stride"], 1);
  const auto& rates = r["sections"]["unified"]["rates"];
  std::set<std::string> methods;
  for (const auto& row : rates) {
    methods.insert(row["method"].get<std::string>());
    EXPECT_EQ(row["task"], "t6");
    EXPECT_EQ(row["n"], 2) << row.dump();  // 2 rollouts, none an error row
  }
  EXPECT_EQ(methods,
            (std::set<std::string>{"vanilla", "gaze-prompt", "aux-loss", "oracle-gaze", "no-crosshair"}));
  EXPECT_FALSE(r["sections"]["unified"]["comparisons"].empty());
  EXPECT_EQ(r["replan"], 1);
  EXPECT_EQ(r["ensemble"], 0.01);
  // Attention on the gaze: the gaze-prompt policy on its export and on the suite, the others on
  // the suite, each with t6's frames scored against chance.
  for (const auto& [policy, datasets] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"policy-vanilla-unified", {"suite"}},
           {"policy-aux-unified", {"suite"}},
           {"policy-gaze-unified", {"export-gaze", "suite"}}})
    for (const auto& d : datasets) {
      const auto& row = r["attention"][policy][d]["t6"];
      EXPECT_GT(row["frames"].get<int>(), 0) << policy << " " << d;
      EXPECT_GT(row["near_chance"].get<double>(), 0.0) << policy << " " << d;
    }
  // Every condition evaluated the same episodes.
  std::set<std::string> seeds;
  for (const auto& m : methods) {
    std::ifstream in(out / ("rollouts-unified-" + m) / "rollouts.csv");
    std::string header, line, seeds_here;
    std::getline(in, header);
    while (std::getline(in, line)) {
      const auto t = analysis::parse_csv_table(header + "\n" + line + "\n", "rollouts.csv");
      seeds_here += t.rows[0][3] + ",";
      EXPECT_TRUE(t.rows[0][10].empty()) << m << ": " << t.rows[0][10];
    }
    seeds.insert(seeds_here);
  }
  EXPECT_EQ(seeds.size(), 1u);

  lines.clear();
  run_benchmark(o);
  int up_to_date = 0, ran = 0;
  for (const auto& l : lines) {
    up_to_date += l.find("up to date") != std::string::npos;
    ran += l.find(" running") != std::string::npos;
  }
  EXPECT_EQ(ran, 0);
  EXPECT_EQ(up_to_date, 2 + 1 + 3 + 1 + 5);  // suite, predictor, export, 3 policies, attention, 5 conditions

  lines.clear();
  o.rollouts = 3;
  const auto r3 = run_benchmark(o);
  ran = 0;
  for (const auto& l : lines)
    if (l.find(" running") != std::string::npos) {
      ++ran;
      EXPECT_NE(l.find("rollouts-"), std::string::npos) << l;
    }
  EXPECT_EQ(ran, 5);
  for (const auto& row : r3["sections"]["unified"]["rates"]) EXPECT_EQ(row["n"], 3);

  // The rollouts ran as 2 concurrent clients over 8 shards (the default); one client, run again
  // on a copy with that stage removed, gives the same rows but for the timing column.
  auto rows_without_seconds = [](const fs::path& csv) {
    std::ifstream in(csv);
    std::stringstream ss;
    ss << in.rdbuf();
    auto t = analysis::parse_csv_table(ss.str(), csv.string());
    for (auto& row : t.rows) row[9].clear();  // seconds
    return t.rows;
  };
  const fs::path serial = out.string() + "-serial";
  fs::remove_all(serial);
  fs::copy(out, serial, fs::copy_options::recursive);
  EXPECT_TRUE(fs::exists(serial / "rollouts-unified-vanilla" / "shards.json"));
  fs::remove_all(serial / "rollouts-unified-vanilla");
  BenchmarkOptions one = o;
  one.out = serial;
  one.rollout_workers = 1;
  run_benchmark(one);
  EXPECT_FALSE(fs::exists(serial / "rollouts-unified-vanilla" / "shards.json"));
  const auto sharded = rows_without_seconds(out / "rollouts-unified-vanilla" / "rollouts.csv");
  EXPECT_EQ(sharded.size(), 3u);
  EXPECT_EQ(sharded, rows_without_seconds(serial / "rollouts-unified-vanilla" / "rollouts.csv"));
  fs::remove_all(serial);

  // --only: a run that holds only the suite and the vanilla policy (copied in) rolls out only
  // the vanilla condition; a rollout stage copied in from another run is then counted, and the
  // conditions neither run nor copied are listed as missing.
  const fs::path part = out.string() + "-part";
  fs::remove_all(part);
  fs::create_directories(part);
  for (const char* stage : {"suite", "policy-vanilla-unified"})
    fs::copy(out / stage, part / stage, fs::copy_options::recursive);
  BenchmarkOptions only = o;
  only.out = part;
  only.only = {"unified-vanilla"};
  lines.clear();
  const auto rv = run_benchmark(only);
  ran = 0;
  for (const auto& l : lines)
    if (l.find(" running") != std::string::npos) {
      ++ran;
      EXPECT_NE(l.find("rollouts-unified-vanilla"), std::string::npos) << l;
    }
  EXPECT_EQ(ran, 1);
  EXPECT_FALSE(fs::exists(part / "predictor"));
  EXPECT_TRUE(rv["attention"].is_null());
  EXPECT_EQ(rv["missing_conditions"].size(), 4u) << rv["missing_conditions"].dump();
  for (const auto& row : rv["sections"]["unified"]["rates"]) EXPECT_EQ(row["method"], "vanilla");
  EXPECT_EQ(rows_without_seconds(part / "rollouts-unified-vanilla" / "rollouts.csv"),
            rows_without_seconds(out / "rollouts-unified-vanilla" / "rollouts.csv"));
  fs::copy(out / "rollouts-unified-oracle-gaze", part / "rollouts-unified-oracle-gaze",
           fs::copy_options::recursive);
  lines.clear();
  const auto rvo = run_benchmark(only);
  for (const auto& l : lines) EXPECT_EQ(l.find(" running"), std::string::npos) << l;
  EXPECT_EQ(rvo["missing_conditions"].size(), 3u);
  std::set<std::string> stitched;
  for (const auto& row : rvo["sections"]["unified"]["rates"])
    stitched.insert(row["method"].get<std::string>());
  EXPECT_EQ(stitched, (std::set<std::string>{"vanilla", "oracle-gaze"}));
  EXPECT_FALSE(rvo["sections"]["unified"]["comparisons"].empty());
  only.only = {"no-such-condition"};
  try {
    run_benchmark(only);
    ADD_FAILURE() << "an --only that matches nothing ran";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("rollouts-unified-gaze-prompt"), std::string::npos) << e.what();
  }
  fs::remove_all(part);

  // Every condition of the full scale has a folder of its own (per-task t1 and t6 once shared one).
  BenchmarkOptions full = only;
  full.scale = "full";
  full.out = out / "full-names";
  try {
    run_benchmark(full);
    ADD_FAILURE() << "an --only that matches nothing ran";
  } catch (const UserError& e) {
    const std::string message = e.what();
    std::istringstream words(message.substr(message.find("they are:") + 9));
    std::vector<std::string> names;
    for (std::string w; words >> w;) names.push_back(w);
    const std::set<std::string> unique(names.begin(), names.end());
    EXPECT_EQ(unique.size(), names.size()) << message;
    EXPECT_EQ(names.size(), 26u) << message;
    EXPECT_TRUE(unique.count("rollouts-per-task-t1-vanilla") && unique.count("rollouts-per-task-t6-vanilla"))
        << message;
  }
  // --per-task adds a task's five conditions; the others keep their names.
  full.per_task = "t6,t4,t1";
  try {
    run_benchmark(full);
    ADD_FAILURE() << "an --only that matches nothing ran";
  } catch (const UserError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("rollouts-per-task-t4-aux-loss"), std::string::npos) << message;
    EXPECT_NE(message.find("rollouts-per-task-t1-vanilla"), std::string::npos) << message;
    EXPECT_EQ(message.find("rollouts-per-task-t5"), std::string::npos) << message;
    std::istringstream words(message.substr(message.find("they are:") + 9));
    std::size_t n = 0;
    for (std::string w; words >> w;) ++n;
    EXPECT_EQ(n, 31u) << message;
  }
  for (const char* bad_list : {"t4", "t1,t4", "t1,t6,t9", "t1,t6,t6"}) {
    full.per_task = bad_list;
    try {
      run_benchmark(full);
      ADD_FAILURE() << "--per-task " << bad_list << " was accepted";
    } catch (const UserError& e) {
      EXPECT_NE(std::string(e.what()).find("--per-task"), std::string::npos) << e.what();
    }
  }

  BenchmarkOptions bad = o;
  bad.scale = "huge";
  EXPECT_THROW(run_benchmark(bad), UserError);
  bad = o;
  bad.eval_seed = 5;
  EXPECT_THROW(run_benchmark(bad), UserError);
  bad = o;
  bad.per_task = "t1,t6";  // the tiny scale has no per-task policies
  EXPECT_THROW(run_benchmark(bad), UserError);
  fs::remove_all(out);
}

}  // namespace
}  // namespace gp::app
