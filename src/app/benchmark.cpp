#include "app/benchmark.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>
#include <tuple>

#include "analysis/report.h"
#include "analysis/rollout_merge.h"
#include "analysis/rollouts.h"
#include "app/demo.h"
#include "closedloop/policies.h"
#include "closedloop/policy_server.h"
#include "closedloop/rollout.h"
#include "core/error.h"
#include "core/json_file.h"
#include "core/shard.h"
#include "core/version.h"
#include "policy/policy_attention.h"
#include "policy/policy_run.h"
#include "policy/policy_train.h"
#include "prompt/export.h"
#include "runtime/cue_factory.h"
#include "serve/proxy.h"
#include "sim/suite.h"
#include "train/checkpoint_dir.h"
#include "train/data.h"
#include "train/encoder_choice.h"
#include "train/evaluate.h"
#include "train/trainer.h"

namespace gp::app {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string hms(double s) {
  const long t = static_cast<long>(s + 0.5);
  char b[32];
  std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return b;
}

std::string key_of(const nlohmann::json& j) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : j.dump()) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return b;
}

struct Scale {
  std::vector<sim::TaskId> suite_tasks;  // training suite and unified policies
  int episodes = 0, rollouts = 0, policy_epochs = 0, predictor_epochs = 0;
  int frame_stride = 1;               // multi-task policies
  int augment_shift = 0;              // px
  std::vector<sim::TaskId> per_task;  // tasks with per-task policies, in task order
  bool cue_ablation = false;          // t6 cue sources
  bool swap = false;                  // t1 instruction swap
};

Scale scale_of(const BenchmarkOptions& o) {
  using sim::TaskId;
  Scale s;
  if (o.scale == "tiny") {
    s.suite_tasks = {TaskId::kT6};
    s.episodes = 4;
    s.rollouts = 2;
    s.policy_epochs = 1;
    s.predictor_epochs = 1;
  } else if (o.scale == "quick") {
    s.suite_tasks = {TaskId::kT1, TaskId::kT6};
    s.episodes = 40;
    s.rollouts = 20;
    s.policy_epochs = 10;
    s.predictor_epochs = 6;
  } else if (o.scale == "full") {
    // Chosen on development seeds (docs/benchmark.md, "Development runs: keypoints and three
    // times the demonstrations"); 8 epochs of 120 episodes per task at stride 4 is the issue's
    // 30-minute budget for a unified policy on the 2-core machine.
    s.suite_tasks = sim::all_tasks();
    s.episodes = 120;
    s.rollouts = 50;
    s.policy_epochs = 8;
    s.predictor_epochs = 8;
    s.frame_stride = 4;
    s.augment_shift = 4;
    s.per_task = {TaskId::kT1, TaskId::kT6};
    s.cue_ablation = s.swap = true;
  } else {
    throw UserError("--scale must be tiny, quick or full, got '" + o.scale + "'");
  }
  if (!o.per_task.empty()) {
    if (s.per_task.empty())
      throw UserError("--per-task: the " + o.scale + " scale has no per-task policies (only --scale full)");
    try {
      s.per_task = sim::parse_task_list(o.per_task);
    } catch (const UserError& e) {
      std::string why = e.what();
      if (why.rfind("--tasks: ", 0) == 0) why.erase(0, 9);
      throw UserError("--per-task '" + o.per_task + "': " + why);
    }
    std::sort(s.per_task.begin(), s.per_task.end());
    for (TaskId needed : {TaskId::kT1, TaskId::kT6})
      if (!std::binary_search(s.per_task.begin(), s.per_task.end(), needed))
        throw UserError("--per-task '" + o.per_task + "' must include " + sim::task_key(needed) +
                        " (the instruction swap and the cue ablation use its policies)");
  }
  if (o.episodes_per_task > 0) s.episodes = o.episodes_per_task;
  if (o.rollouts > 0) s.rollouts = o.rollouts;
  if (o.policy_epochs > 0) s.policy_epochs = o.policy_epochs;
  if (o.predictor_epochs > 0) s.predictor_epochs = o.predictor_epochs;
  if (o.policy_frame_stride > 0) s.frame_stride = o.policy_frame_stride;
  if (o.policy_augment_shift >= 0) s.augment_shift = o.policy_augment_shift;
  if (o.rollout_workers < 1) throw UserError("--rollout-workers must be >= 1");
  if (s.episodes < 2) throw UserError("--episodes-per-task must be >= 2 (a train/validation split per task)");
  return s;
}

// The ensemble weight, null when the rollouts execute the newest chunk alone.
nlohmann::json ensemble_json(const BenchmarkOptions& o) {
  return o.ensemble ? nlohmann::json(*o.ensemble) : nlohmann::json(nullptr);
}

std::vector<std::string> task_keys(const std::vector<sim::TaskId>& tasks) {
  std::vector<std::string> k;
  for (auto t : tasks) k.push_back(sim::task_key(t));
  return k;
}

// The stage bookkeeping: OUT/<name>/stage.json {"key"} marks a finished stage.
class Stages {
 public:
  Stages(fs::path out, int total, const BenchmarkOptions& o) : out_(std::move(out)), total_(total), o_(o) {}

  // Runs `body` into OUT/<name> unless it is complete for `config`; returns the stage's key.
  // `keep_partial`: an unfinished stage with the same key resumes in place (its body resumes).
  // `needed` false (outside --only): the key only; nothing is run, checked or counted.
  std::string run(const std::string& name, const nlohmann::json& config, bool keep_partial,
                  const std::function<void(const fs::path&)>& body, bool needed = true) {
    const fs::path dir = out_ / name;
    const std::string key = key_of(config);
    if (!needed) return key;
    ++index_;
    const fs::path stage_json = dir / "stage.json";
    if (complete(name, key)) {
      line(name, "up to date", 0.0);
      return key;
    }
    const fs::path partial = dir / "stage.partial.json";
    const bool resume =
        keep_partial && fs::exists(partial) && gp::read_json_file(partial).value("key", "") == key;
    if (!resume) fs::remove_all(dir);
    fs::create_directories(dir);
    gp::write_json_atomic(partial, nlohmann::json{{"key", key}, {"config", config}});
    line(name, resume ? "resuming" : "running", 0.0);
    const auto t0 = Clock::now();
    body(dir);
    const double secs = since(t0);
    ran_seconds_ += secs;
    ++ran_;
    gp::write_json_atomic(
        stage_json,
        nlohmann::json{{"key", key}, {"config", config}, {"seconds", secs}, {"commit", git_commit()}});
    fs::remove(partial);
    line(name, "done", secs);
    return key;
  }

  // Whether OUT/<name> holds a finished stage of `key` (one run here, or copied in).
  bool complete(const std::string& name, const std::string& key) const {
    const fs::path stage_json = out_ / name / "stage.json";
    return fs::exists(stage_json) && gp::read_json_file(stage_json).value("key", "") == key;
  }

 private:
  void line(const std::string& name, const std::string& what, double secs) {
    if (!o_.log) return;
    const double elapsed = since(t0_);
    std::string eta = "?";
    if (ran_ > 0 && index_ < total_) eta = hms(ran_seconds_ / ran_ * (total_ - index_));
    if (index_ >= total_ && what == "done") eta = "0:00:00";
    char b[256];
    std::snprintf(b, sizeof b, "benchmark [%d/%d] %-34s %-10s%s  elapsed %s  ETA %s", index_, total_,
                  name.c_str(), what.c_str(), secs > 0 ? (" (" + hms(secs) + ")").c_str() : "",
                  hms(elapsed).c_str(), eta.c_str());
    o_.log(b);
  }

  fs::path out_;
  int total_ = 0, index_ = 0, ran_ = 0;
  double ran_seconds_ = 0.0;
  const BenchmarkOptions& o_;
  Clock::time_point t0_ = Clock::now();
};

// A policy server (and optionally the proxy in front of it) on loopback ports for one stage.
class Servers {
 public:
  Servers(const fs::path& policy_run, const std::string& cue, const fs::path& predictor) {
    closedloop::PolicyServerOptions p;
    p.port = 0;
    p.make_policy = closedloop::make_policy_factory(policy_run.string(), 10);
    policy_ = std::make_unique<closedloop::PolicyServer>(std::move(p));
    policy_thread_ = std::thread([this] { policy_->run(); });
    url_ = "ws://127.0.0.1:" + std::to_string(policy_->port());
    if (!cue.empty()) {
      serve::ProxyOptions x;
      x.upstream = url_;
      x.port = 0;
      x.threads = 2;
      x.processor.head_key = "images/cam_high";
      CueOptions co;
      x.make_cue =
          runtime::make_cue_factory(cue, co, cue == "gaze" ? predictor.string() : std::string(), "cpu");
      proxy_ = std::make_unique<serve::ProxyServer>(std::move(x));
      proxy_thread_ = std::thread([this] { proxy_->run(); });
      url_ = "ws://127.0.0.1:" + std::to_string(proxy_->port());
    }
  }
  ~Servers() {
    if (proxy_) {
      proxy_->stop();
      proxy_thread_.join();
    }
    policy_->stop();
    policy_thread_.join();
  }
  const std::string& url() const { return url_; }

 private:
  std::unique_ptr<closedloop::PolicyServer> policy_;
  std::unique_ptr<serve::ProxyServer> proxy_;
  std::thread policy_thread_, proxy_thread_;
  std::string url_;
};

// One evaluated condition.
struct Condition {
  std::string section;  // results.json section
  std::string method;   // rollouts.csv method
  std::string policy;   // policy stage name
  std::string cue;      // proxy cue; empty: no proxy
  bool oracle = false;
  std::vector<sim::TaskId> tasks;
  std::string instruction;  // empty: each seed's own
};

// The rollout stage's folder of a condition (also where statistics and cue quality read it).
// Unique per condition: a per-task condition names its task (t1's and t6's vanilla differ).
std::string rollout_stage(const Condition& c) {
  std::string name = "rollouts-" + c.section + "-";
  if (c.section == "per-task")
    for (const sim::TaskId t : c.tasks) name += sim::task_key(t) + "-";
  name += c.method;
  for (char& ch : name)
    if (ch == ' ' || ch == '|') ch = '_';
  return name;
}

// Appends `from`'s rows (everything after its header line) to `to`, writing the header first
// when `to` is empty; a header unlike the one already in `to` is an error naming the file.
void append_csv(const fs::path& from, std::string& to) {
  std::ifstream in(from);
  std::string header, line;
  std::getline(in, header);
  if (to.empty()) {
    to = header + "\n";
  } else if (to.compare(0, to.find('\n'), header) != 0) {
    throw UserError(from.string() + ": header '" + header + "' differs from the other shards' '" +
                    to.substr(0, to.find('\n')) + "'");
  }
  while (std::getline(in, line)) to += line + "\n";
}

// A rollout stage as `workers` concurrent clients (BenchmarkOptions::rollout_workers): shards
// shard-K/ of the stage folder, merged into rollouts.csv, cues.csv and closures.csv in shard order.
void run_sharded_rollouts(const closedloop::RolloutOptions& base, int workers) {
  const fs::path shards_json = base.out / "shards.json";
  const bool sharded_before = fs::exists(shards_json);
  if (workers <= 1 && !sharded_before) {
    closedloop::run_rollouts(base);
    return;
  }
  int shards = 4 * workers;
  if (sharded_before)
    shards = gp::read_json_file(shards_json).at("shards").get<int>();
  else
    gp::write_json_atomic(shards_json, nlohmann::json{{"shards", shards}});
  auto shard_dir = [&](int k) { return base.out / ("shard-" + std::to_string(k)); };
  std::atomic<int> next{0};
  std::mutex failed_mutex;
  std::exception_ptr failed;
  std::vector<std::thread> pool;
  for (int w = 0; w < workers; ++w)
    pool.emplace_back([&] {
      for (int k = next++; k < shards; k = next++) {
        closedloop::RolloutOptions ro = base;
        ro.shard = Shard{k, shards};
        ro.out = shard_dir(k);
        try {
          closedloop::run_rollouts(ro);
        } catch (...) {
          const std::lock_guard<std::mutex> lock(failed_mutex);
          if (!failed) failed = std::current_exception();
          return;
        }
      }
    });
  for (auto& t : pool) t.join();
  if (failed) std::rethrow_exception(failed);
  std::vector<fs::path> csvs;
  std::string cues, closures;
  for (int k = 0; k < shards; ++k) {
    if (fs::exists(shard_dir(k) / "rollouts.csv")) csvs.push_back(shard_dir(k) / "rollouts.csv");
    if (fs::exists(shard_dir(k) / "cues.csv")) append_csv(shard_dir(k) / "cues.csv", cues);
    if (fs::exists(shard_dir(k) / "closures.csv")) append_csv(shard_dir(k) / "closures.csv", closures);
  }
  fs::remove(base.out / "rollouts.csv");
  analysis::merge_rollout_csvs(csvs, base.out / "rollouts.csv");
  if (!cues.empty()) gp::write_text_atomic(base.out / "cues.csv", cues);
  if (!closures.empty()) gp::write_text_atomic(base.out / "closures.csv", closures);
}

struct PolicySpec {
  std::string name;     // stage name
  std::string dataset;  // "suite" or an export stage name
  std::vector<sim::TaskId> tasks;
  double aux = 0.0;
};

// The paper's tab:main_results (success %, 50 rollouts per cell): vanilla, aux-loss, gaze-prompt.
nlohmann::json paper_main_results() {
  return {{"t1", {{"vanilla", 38}, {"aux-loss", 60}, {"gaze-prompt", 72}}},
          {"t2", {{"vanilla", 30}, {"aux-loss", 44}, {"gaze-prompt", 52}}},
          {"t3", {{"vanilla", 16}, {"aux-loss", 8}, {"gaze-prompt", 44}}},
          {"t4", {{"vanilla", 42}, {"aux-loss", 20}, {"gaze-prompt", 44}}},
          {"t5", {{"vanilla", 18}, {"aux-loss", 44}, {"gaze-prompt", 72}}},
          {"t6", {{"vanilla", 14}, {"aux-loss", 24}, {"gaze-prompt", 52}}},
          {"mean", {{"vanilla", 26.3}, {"aux-loss", 33.3}, {"gaze-prompt", 56.0}}}};
}

std::string markdown_section(const std::string& title, const analysis::RolloutTables& t,
                             const nlohmann::json& paper) {
  std::string md =
      "## " + title +
      "\n\n| method | task | n | success | rate % | Wilson 95% | paper % |\n|---|---|---|---|---|---|---|\n";
  char b[256];
  for (const auto& r : t.rates) {
    std::string p = "";
    const std::string task = r.task == analysis::kPooledTask ? "mean" : r.task;
    if (paper.contains(task) && paper[task].contains(r.method)) p = paper[task][r.method].dump();
    std::snprintf(b, sizeof b, "| %s | %s | %lld | %lld | %.1f | %.1f-%.1f | %s |\n", r.method.c_str(),
                  r.task.c_str(), static_cast<long long>(r.n), static_cast<long long>(r.successes), r.rate,
                  r.wilson_low, r.wilson_high, p.c_str());
    md += b;
  }
  if (!t.comparisons.empty()) {
    md += "\n| method | vs | task | delta pts | Fisher p | headroom gain % |\n|---|---|---|---|---|---|\n";
    for (const auto& c : t.comparisons) {
      std::snprintf(b, sizeof b, "| %s | %s | %s | %+.1f | %.3g | %.1f |\n", c.method.c_str(),
                    c.baseline.c_str(), c.task.c_str(), c.delta_pts, c.p_fisher, c.headroom_gain);
      md += b;
    }
  }
  return md + "\n";
}

}  // namespace

nlohmann::json run_benchmark(const BenchmarkOptions& o) {
  const auto t0 = Clock::now();
  const Scale sc = scale_of(o);
  if (o.train_seed >= sim::kFirstEvalSeed)
    throw UserError("--train-seed must be below 2^31 (the evaluation range starts there)");
  if (o.eval_seed < sim::kFirstEvalSeed) throw UserError("--eval-seed must be >= 2^31 (an evaluation seed)");
  fs::create_directories(o.out);
  using sim::TaskId;

  // --- what to build ---
  std::vector<std::string> exports = {"gaze"};
  if (sc.cue_ablation)
    for (const char* c : {"kalman-future", "current", "random", "none"}) exports.push_back(c);
  std::vector<PolicySpec> policies;
  auto add_policies = [&](const std::string& suffix, const std::vector<TaskId>& tasks) {
    policies.push_back({"policy-vanilla" + suffix, "suite", tasks, 0.0});
    policies.push_back({"policy-gaze" + suffix, "export-gaze", tasks, 0.0});
    policies.push_back({"policy-aux" + suffix, "suite", tasks, o.aux_gaze_weight});
  };
  add_policies("-unified", sc.suite_tasks);
  for (TaskId t : sc.per_task) add_policies("-" + sim::task_key(t), {t});
  if (sc.cue_ablation)
    for (std::size_t i = 1; i < exports.size(); ++i)
      policies.push_back({"policy-cue-" + exports[i] + "-t6", "export-" + exports[i], {TaskId::kT6}, 0.0});

  std::vector<Condition> conditions;
  auto add_main = [&](const std::string& section, const std::string& suffix,
                      const std::vector<TaskId>& tasks) {
    conditions.push_back({section, "vanilla", "policy-vanilla" + suffix, "", false, tasks, ""});
    conditions.push_back({section, "gaze-prompt", "policy-gaze" + suffix, "gaze", false, tasks, ""});
    conditions.push_back({section, "aux-loss", "policy-aux" + suffix, "", false, tasks, ""});
    conditions.push_back({section, "oracle-gaze", "policy-gaze" + suffix, "", true, tasks, ""});
    conditions.push_back({section, "no-crosshair", "policy-gaze" + suffix, "none", false, tasks, ""});
  };
  add_main("unified", "-unified", sc.suite_tasks);
  for (TaskId t : sc.per_task) add_main("per-task", "-" + sim::task_key(t), {t});
  if (sc.cue_ablation) {
    conditions.push_back(
        {"cue-ablation", "gaze-predictor", "policy-gaze-t6", "gaze", false, {TaskId::kT6}, ""});
    for (std::size_t i = 1; i < exports.size(); ++i)
      conditions.push_back({"cue-ablation",
                            exports[i],
                            "policy-cue-" + exports[i] + "-t6",
                            exports[i],
                            false,
                            {TaskId::kT6},
                            ""});
  }
  if (sc.swap)
    for (const auto& instr : sim::task_instructions(TaskId::kT1))
      for (const auto& [m, p, cue] : std::vector<std::tuple<std::string, std::string, std::string>>{
               {"vanilla", "policy-vanilla-t1", ""},
               {"aux-loss", "policy-aux-t1", ""},
               {"gaze-prompt", "policy-gaze-t1", "gaze"}})
        conditions.push_back({"swap", m + " | " + instr, p, cue, false, {TaskId::kT1}, instr});

  {
    std::set<std::string> names;
    for (const auto& c : conditions)
      GP_CHECK(names.insert(rollout_stage(c)).second, "two benchmark conditions share a rollout stage");
  }

  // --only: the selected conditions and what they are built from.
  std::set<std::string> needed;  // stage names to run
  const bool everything = o.only.empty();
  if (!everything) {
    std::set<std::string> matched;
    for (const auto& c : conditions) {
      const std::string name = rollout_stage(c);
      bool hit = false;
      for (const auto& pattern : o.only)
        if (name.find(pattern) != std::string::npos) hit = true, matched.insert(pattern);
      if (!hit) continue;
      needed.insert(name);
      needed.insert(c.policy);
      if (c.cue == "gaze") needed.insert("predictor");
    }
    for (const auto& p : policies)
      if (needed.count(p.name) && p.dataset != "suite") needed.insert(p.dataset);
    for (const auto& pattern : o.only)
      if (!matched.count(pattern)) {
        std::string message =
            "--only '" + pattern + "' matches no rollout stage of the " + o.scale + " scale; they are:";
        for (const auto& c : conditions) message.append(" ").append(rollout_stage(c));
        throw UserError(message);
      }
    needed.insert("suite");
  }
  const std::vector<std::string> unified_policies = {"policy-vanilla-unified", "policy-aux-unified",
                                                     "policy-gaze-unified"};
  const bool run_attention =
      everything || std::all_of(unified_policies.begin(), unified_policies.end(),
                                [&](const std::string& p) { return needed.count(p) > 0; });
  auto is_needed = [&](const std::string& stage) { return everything || needed.count(stage) > 0; };
  const int total = everything ? 3 + static_cast<int>(exports.size() + policies.size() + conditions.size())
                               : static_cast<int>(needed.size()) + (run_attention ? 1 : 0);
  Stages stages(o.out, total, o);
  std::map<std::string, std::string> keys;

  // --- the training suite ---
  keys["suite"] = stages.run(
      "suite", {{"tasks", task_keys(sc.suite_tasks)}, {"episodes", sc.episodes}, {"seed", o.train_seed}},
      false, [&](const fs::path& dir) {
        sim::SuiteOptions so;
        so.out = dir / "dataset";
        so.tasks = sc.suite_tasks;
        so.episodes_per_task = sc.episodes;
        so.seed = o.train_seed;
        sim::write_suite(so);
      });
  const fs::path suite = o.out / "suite" / "dataset";

  // --- the gaze predictor (the demo's tiny-encoder configuration) ---
  keys["predictor"] = stages.run(
      "predictor",
      {{"suite", keys["suite"]}, {"epochs", sc.predictor_epochs}, {"seed", o.train_seed}, {"readout", "val"}},
      true,
      [&](const fs::path& dir) {
        const DemoOptions d;
        auto source = train::open_lerobot_gaze(suite);
        train::TrainOptions to;
        to.out = dir / "run";
        to.cache_dir = dir / "feature-cache";
        to.dataset = fs::absolute(suite).string();
        to.seed = o.train_seed;
        to.progress = o.progress;
        apply_demo_training(to, d);
        to.epochs = sc.predictor_epochs;
        to.resume = train::has_checkpoint_dir(to.out);
        std::unique_ptr<model::FrozenEncoders> enc;
        to.encoder_json = train::prepare_encoders({"", "tiny", false}, to.out, torch::kCPU, enc);
        train::train_predictor(*source, *enc, to);
        enc.reset();
        auto run = model::load_predictor_run(to.out, torch::kCPU);
        train::select_readout(run, *source, to.cache_dir);
      },
      is_needed("predictor"));
  const fs::path predictor = o.out / "predictor" / "run";

  // --- prompted exports ---
  for (const auto& cue : exports) {
    keys["export-" + cue] = stages.run(
        "export-" + cue, {{"suite", keys["suite"]}, {"cue", cue}, {"seed", o.train_seed}}, false,
        [&](const fs::path& dir) {
          prompt::ExportOptions eo;
          eo.in = suite;
          eo.out = dir / "dataset";
          eo.cue = cue;
          eo.seed = o.train_seed;
          prompt::export_dataset(eo);
        },
        is_needed("export-" + cue));
  }

  // --- policies ---
  for (const auto& p : policies) {
    const std::string data_key = keys.at(p.dataset);
    // The stride exists for the memory of multi-task suites; a single task's frames fit, and a
    // strided single-task policy would see a K-th of the optimiser steps per epoch.
    const int stride = p.tasks.size() > 1 ? sc.frame_stride : 1;
    keys[p.name] = stages.run(
        p.name,
        {{"dataset", p.dataset},
         {"data_key", data_key},
         {"tasks", task_keys(p.tasks)},
         {"aux", p.aux},
         {"epochs", sc.policy_epochs},
         {"frame_stride", stride},
         {"augment_shift", sc.augment_shift},
         {"network", policy::PolicyTrainOptions{}.config.to_json()},
         {"seed", o.train_seed}},
        true,
        [&](const fs::path& dir) {
          policy::PolicyTrainOptions po;
          po.dataset = p.dataset == "suite" ? suite : o.out / p.dataset / "dataset";
          po.out = dir / "run";
          po.tasks = task_keys(p.tasks);
          po.aux_gaze_weight = p.aux;
          po.epochs = sc.policy_epochs;
          po.frame_stride = stride;
          po.augment_shift = sc.augment_shift;
          po.seed = o.train_seed;
          po.progress = o.progress;
          po.resume = train::has_checkpoint_dir(po.out);
          po.log = o.log;
          policy::train_policy(po);
        },
        is_needed(p.name));
  }

  // --- attention on the gaze (docs/policy.md): the unified policies on their own training data,
  // the gaze-prompt policy also on the suite without crosshairs ---
  const std::vector<std::pair<std::string, std::vector<std::string>>> attention_runs = {
      {"policy-vanilla-unified", {"suite"}},
      {"policy-aux-unified", {"suite"}},
      {"policy-gaze-unified", {"export-gaze", "suite"}}};
  nlohmann::json attention_config = {{"frame_stride", 20}, {"max_frames", 300}};
  for (const auto& [policy_stage, datasets] : attention_runs) {
    attention_config[policy_stage] = keys.at(policy_stage);
    for (const auto& d : datasets) attention_config[d] = keys.at(d);
  }
  const std::string attention_key = stages.run(
      "attention", attention_config, false,
      [&](const fs::path& dir) {
        std::map<std::string, std::shared_ptr<policy::PolicyRunner>> runners;
        std::map<std::string, std::vector<std::string>> policies_on;  // dataset -> policy stages
        for (const auto& [policy_stage, datasets] : attention_runs) {
          runners[policy_stage] = policy::PolicyRunner::load(o.out / policy_stage / "run");
          for (const auto& d : datasets) policies_on[d].push_back(policy_stage);
        }
        nlohmann::json out = nlohmann::json::object();
        for (const auto& [d, stages_on_d] : policies_on) {  // each dataset decoded once
          policy::GazeAttentionOptions ao;
          ao.dataset = d == "suite" ? suite : o.out / d / "dataset";
          ao.frame_stride = attention_config["frame_stride"].get<int>();
          ao.max_frames_per_task = attention_config["max_frames"].get<int>();
          std::vector<policy::PolicyRunner*> on;
          for (const auto& stage_name : stages_on_d) on.push_back(runners.at(stage_name).get());
          const auto results = policy::gaze_attention(on, ao);
          for (std::size_t i = 0; i < on.size(); ++i) {
            nlohmann::json rows = nlohmann::json::object();
            for (const auto& r : results[i]) rows[r.task] = policy::to_json(r);
            out[stages_on_d[i]][d] = rows;
          }
        }
        gp::write_json_atomic(dir / "attention.json", out);
      },
      run_attention);

  // --- rollouts ---
  std::map<std::string, std::string> rollout_keys;
  for (const auto& c : conditions) {
    const std::string name = rollout_stage(c);
    const nlohmann::json config = {{"policy_key", keys.at(c.policy)},
                                   {"predictor_key", c.cue == "gaze" ? keys["predictor"] : ""},
                                   {"cue", c.cue},
                                   {"oracle", c.oracle},
                                   {"tasks", task_keys(c.tasks)},
                                   {"instruction", c.instruction},
                                   {"episodes", sc.rollouts},
                                   {"seed", o.eval_seed},
                                   {"replan", o.replan},
                                   {"ensemble", ensemble_json(o)},
                                   {"stream", o.stream},
                                   {"method", c.method}};
    rollout_keys[name] = stages.run(
        name, config, true,
        [&](const fs::path& dir) {
          Servers servers(o.out / c.policy / "run", c.cue, predictor);
          closedloop::RolloutOptions ro;
          ro.server = servers.url();
          ro.tasks = c.tasks;
          ro.episodes = sc.rollouts;
          ro.seed = o.eval_seed;
          ro.out = dir;
          ro.method = c.method;
          ro.instruction = c.instruction;
          ro.replan = o.replan;
          ro.ensemble = o.ensemble;
          ro.oracle_gaze = c.oracle;
          ro.stream = o.stream;
          ro.cue_log = !c.cue.empty() || c.oracle;
          ro.timeout_s = 120.0;
          run_sharded_rollouts(ro, o.rollout_workers);
        },
        is_needed(name));
  }

  // --- statistics and report: every condition whose rollout stage is complete for the current
  // configuration (run now, earlier, or copied in from another run), the others listed ---
  std::map<std::string, std::vector<analysis::Rollout>> by_section;
  std::vector<std::string> section_order;
  nlohmann::json missing = nlohmann::json::array();
  std::vector<Condition> done;
  for (const auto& c : conditions) {
    const std::string name = rollout_stage(c);
    if (!stages.complete(name, rollout_keys.at(name))) {
      missing.push_back(name);
      continue;
    }
    done.push_back(c);
    auto rows = analysis::read_rollouts_csv(o.out / name / "rollouts.csv");
    if (!by_section.count(c.section)) section_order.push_back(c.section);
    auto& v = by_section[c.section];
    v.insert(v.end(), rows.begin(), rows.end());
  }
  nlohmann::json sections = nlohmann::json::object();
  std::string md = "# gazeprompt benchmark (" + o.scale + ")\n\n";
  std::optional<analysis::RolloutTables> main_tables;
  for (const auto& s : section_order) {
    const std::optional<std::string> baseline =
        s == "swap" ? std::nullopt : std::optional<std::string>(s == "cue-ablation" ? "none" : "vanilla");
    const auto tables = analysis::summarize_rollouts(by_section[s], baseline);
    sections[s] = analysis::to_json(tables);
    md += markdown_section(
        s, tables, s == "swap" || s == "cue-ablation" ? nlohmann::json::object() : paper_main_results());
    if (s == "unified") main_tables = tables;
  }
  // Closed-loop cue quality: per condition with a cue, the median distance (2160-px units) of
  // the drawn cue from the operator's own gaze over the requests where both exist.
  nlohmann::json cue_errors = nlohmann::json::object();
  for (const auto& c : done) {
    const std::string name = rollout_stage(c);
    const fs::path log = o.out / name / "cues.csv";
    if (!fs::exists(log)) continue;
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    const auto t = analysis::parse_csv_table(ss.str(), log.string());
    std::map<std::string, std::vector<double>> by_task;
    std::map<std::string, std::int64_t> requests;
    for (const auto& r : t.rows) {
      ++requests[r[1]];
      if (r[4].empty() || r[8] != "1") continue;
      const double dx = std::stod(r[4]) - std::stod(r[6]), dy = std::stod(r[5]) - std::stod(r[7]);
      by_task[r[1]].push_back(std::hypot(dx, dy) * 2160.0 / 224.0);
    }
    nlohmann::json j = nlohmann::json::object();
    for (auto& [task, v] : by_task) {
      std::sort(v.begin(), v.end());
      j[task] = {{"median_l2_2160", v[v.size() / 2]}, {"requests", requests[task]}, {"with_cue", v.size()}};
    }
    cue_errors[c.section + "/" + c.method] = j;
  }
  const bool have_attention = stages.complete("attention", attention_key);
  const nlohmann::json attention =
      have_attention ? read_json_file(o.out / "attention" / "attention.json") : nlohmann::json(nullptr);
  if (have_attention) {
    md +=
        "## Attention on the gaze\n\nThe share of each policy's language-to-vision attention on the 3x3 head "
        "cells around the recorded gaze, in multiples of a uniform map's (docs/policy.md, "
        "`policy-attention`; training-suite frames, every 20th, at most 300 per task).\n\n"
        "| policy | frames of |";
    std::vector<std::string> attention_tasks;
    for (const auto& [task, row] : attention["policy-vanilla-unified"]["suite"].items()) {
      attention_tasks.push_back(task);
      md += " " + task + " |";
    }
    md += "\n|---|---|";
    for (std::size_t i = 0; i < attention_tasks.size(); ++i) md += "---|";
    md += "\n";
    for (const auto& [policy_stage, datasets] : attention_runs)
      for (const auto& d : datasets) {
        md += "| " + policy_stage + " | " + d + " |";
        for (const auto& task : attention_tasks) {
          const auto& r = attention[policy_stage][d][task];
          char cell[32];
          std::snprintf(cell, sizeof cell, " %.2f |",
                        r["near_mass"].get<double>() / std::max(1e-12, r["near_chance"].get<double>()));
          md += cell;
        }
        md += "\n";
      }
    md += "\n";
  }
  if (!missing.empty()) {
    md += "Conditions not rolled out for this configuration yet (`benchmark --only`):";
    for (const auto& m : missing) md += " " + m.get<std::string>();
    md += "\n";
  }
  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  nlohmann::json results = {
      {"scale", o.scale},
      {"commit", git_commit()},
      {"machine", {{"host", host}, {"hardware_threads", std::thread::hardware_concurrency()}}},
      {"wall_s", since(t0)},
      {"train_seed", o.train_seed},
      {"eval_seed", o.eval_seed},
      {"episodes_per_task", sc.episodes},
      {"rollouts_per_condition", sc.rollouts},
      {"per_task_tasks", task_keys(sc.per_task)},
      {"policy_epochs", sc.policy_epochs},
      {"policy_frame_stride", sc.frame_stride},
      {"policy_augment_shift", sc.augment_shift},
      {"rollout_workers", o.rollout_workers},
      {"aux_gaze_weight", o.aux_gaze_weight},
      {"replan", o.replan},
      {"ensemble", ensemble_json(o)},
      {"stream", o.stream},
      {"missing_conditions", missing},
      {"cue_error", cue_errors},
      {"attention", attention},
      {"sections", sections},
      {"paper", {{"main_results", paper_main_results()}}}};
  gp::write_json_atomic(o.out / "results.json", results);
  gp::write_text_atomic(o.out / "results.md", md);
  analysis::ReportInputs ri;
  if (stages.complete("predictor", keys["predictor"])) ri.run = predictor;
  ri.dataset_label = "gazeprompt benchmark (" + o.scale + "), suite " + suite.string();
  ri.rollouts = main_tables;
  gp::write_text_atomic(o.out / "report.html", analysis::render_report(ri));
  if (o.log)
    o.log("benchmark: wrote " + (o.out / "results.json").string() + ", results.md and report.html in " +
          hms(since(t0)));
  return results;
}

}  // namespace gp::app
