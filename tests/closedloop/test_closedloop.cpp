// The closed loop over the real protocol, in process: rollout client -> (gazeprompt serve) ->
// policy server. Expert and zero policies, the failure modes of a policy server, resume, and the
// recorded expert rollout against the dataset `sim` writes.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "analysis/rollouts.h"
#include "closedloop/policies.h"
#include "closedloop/policy_server.h"
#include "closedloop/rollout.h"
#include "core/error.h"
#include "io/lerobot.h"
#include "serve/proxy.h"
#include "sim/suite.h"

namespace fs = std::filesystem;

namespace gp::closedloop {
namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("gp_closedloop_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// A policy server on a free port, served from a background thread.
class Server {
 public:
  explicit Server(std::function<std::unique_ptr<Policy>()> make) {
    PolicyServerOptions o;
    o.port = 0;
    o.make_policy = std::move(make);
    server_ = std::make_unique<PolicyServer>(std::move(o));
    thread_ = std::thread([this] { server_->run(); });
  }
  ~Server() {
    server_->stop();
    thread_.join();
  }
  std::string url() const { return "ws://127.0.0.1:" + std::to_string(server_->port()); }
  const PolicyServerStats& stats() const { return server_->stats(); }

 private:
  std::unique_ptr<PolicyServer> server_;
  std::thread thread_;
};

class Proxy {
 public:
  explicit Proxy(const std::string& upstream) {
    serve::ProxyOptions o;
    o.upstream = upstream;
    o.port = 0;
    o.processor.head_key = "images/cam_high";
    o.make_cue = [] { return make_position_cue("none", CueOptions{}); };
    proxy_ = std::make_unique<serve::ProxyServer>(std::move(o));
    thread_ = std::thread([this] { proxy_->run(); });
  }
  ~Proxy() {
    proxy_->stop();
    thread_.join();
  }
  std::string url() const { return "ws://127.0.0.1:" + std::to_string(proxy_->port()); }
  const serve::ProxyStats& stats() const { return proxy_->stats(); }

 private:
  std::unique_ptr<serve::ProxyServer> proxy_;
  std::thread thread_;
};

RolloutOptions options(const std::string& url, const fs::path& out, int episodes) {
  RolloutOptions o;
  o.server = url;
  o.out = out;
  o.episodes = episodes;
  o.timeout_s = 10.0;
  return o;
}

TEST(ClosedLoop, ExpertSucceedsThroughTheProtocolAndTheProxy) {
  Server server([] { return make_builtin_policy("expert", 10); });
  Proxy proxy(server.url());
  const fs::path out = fresh_dir("expert");
  RolloutOptions o = options(proxy.url(), out, 2);
  o.method = "expert";
  const RolloutSummary s = run_rollouts(o);
  for (const auto& e : s.episodes)
    if (!e.error.empty())
      ADD_FAILURE() << sim::task_key(e.task) << " episode " << e.episode << ": " << e.error;
  EXPECT_EQ(s.run, 12);
  EXPECT_EQ(s.errors, 0);
  EXPECT_EQ(s.successes, 12);
  EXPECT_EQ(proxy.stats().connections.load(), 12) << "one connection per episode";
  // rollouts.csv feeds the statistics as it is.
  const auto rows = analysis::read_rollouts_csv(out / "rollouts.csv");
  ASSERT_EQ(rows.size(), 12u);
  for (const auto& r : rows) {
    EXPECT_EQ(r.method, "expert");
    EXPECT_TRUE(r.success);
    ASSERT_TRUE(r.stage.has_value());
  }
  // closures.csv: every closure of the expert takes what it reaches for.
  const auto closures = analysis::parse_csv_table(slurp(out / "closures.csv"), "closures.csv");
  ASSERT_EQ(closures.header, (std::vector<std::string>{"method", "task", "episode", "arm", "step", "took",
                                                       "nearest", "dxy_m", "dz_m"}));
  ASSERT_FALSE(closures.rows.empty());
  std::set<std::string> episodes;
  for (const auto& row : closures.rows) {
    EXPECT_EQ(row[0], "expert");
    EXPECT_FALSE(row[5].empty()) << row[1] << " step " << row[4];
    EXPECT_LT(std::stod(row[7]), 0.05) << row[1] << " step " << row[4];
    episodes.insert(row[1] + "/" + row[2]);
  }
  EXPECT_EQ(episodes.size(), 12u) << "every episode grasps something";
  fs::remove_all(out);
}

// --stream sends every frame but executes the same actions; --cue-log logs a row per request
// (the random cue through the proxy draws on every frame, so every row has a cue); --oracle-gaze
// draws the operator's crosshair, which the expert ignores.
TEST(ClosedLoop, StreamCueLogAndOracleGaze) {
  Server server([] { return make_builtin_policy("expert", 10); });
  serve::ProxyOptions po;
  po.upstream = server.url();
  po.port = 0;
  po.processor.head_key = "images/cam_high";
  po.make_cue = [] { return make_position_cue("random", CueOptions{}); };
  serve::ProxyServer proxy(std::move(po));
  std::thread pt([&] { proxy.run(); });
  const std::string url = "ws://127.0.0.1:" + std::to_string(proxy.port());
  const fs::path a = fresh_dir("plain"), b = fresh_dir("stream");
  RolloutOptions o = options(url, a, 1);
  o.tasks = {sim::TaskId::kT6};
  const auto plain = run_rollouts(o);
  o.out = b;
  o.stream = true;
  o.cue_log = true;
  o.oracle_gaze = true;
  const auto streamed = run_rollouts(o);
  proxy.stop();
  pt.join();
  ASSERT_EQ(plain.episodes.size(), 1u);
  ASSERT_EQ(streamed.episodes.size(), 1u);
  const auto& p = plain.episodes[0];
  const auto& q = streamed.episodes[0];
  EXPECT_TRUE(p.success);
  EXPECT_EQ(q.success, p.success);
  EXPECT_EQ(q.steps, p.steps);
  EXPECT_EQ(q.progress, p.progress);
  EXPECT_EQ(q.requests, q.steps);
  EXPECT_LT(p.requests, p.steps / 3);
  const auto log = analysis::parse_csv_table(slurp(b / "cues.csv"), "cues.csv");
  ASSERT_EQ(static_cast<int>(log.rows.size()), q.requests);
  EXPECT_EQ(log.header[4], "cue_x");
  int with_cue = 0;
  for (const auto& r : log.rows) with_cue += !r[4].empty();
  EXPECT_EQ(with_cue, q.requests);
  RolloutOptions bad = o;
  bad.instruction = "catch the rolling ping-pong ball and place it into the bin";
  EXPECT_THROW(run_rollouts(bad), UserError);
  fs::remove_all(a);
  fs::remove_all(b);
}

// ACT's weighting: the oldest chunk weighs 1, the next exp(-m), ...; chunks that ended are dropped.
TEST(ClosedLoop, ChunkEnsembleIsTheWeightedMeanOfTheChunksCoveringAStep) {
  auto chunk = [](double base, int rows) {
    std::vector<sim::State14> c(static_cast<std::size_t>(rows));
    for (int r = 0; r < rows; ++r) c[static_cast<std::size_t>(r)].fill(base + r);
    return c;
  };
  ChunkEnsemble e(0.5);
  e.add(0, chunk(0.0, 3));  // steps 0..2: 0, 1, 2
  EXPECT_DOUBLE_EQ(e.action(0)[0], 0.0);
  e.add(1, chunk(10.0, 3));  // steps 1..3: 10, 11, 12
  const double w = std::exp(-0.5);
  EXPECT_DOUBLE_EQ(e.action(1)[13], (1.0 + w * 10.0) / (1.0 + w));
  EXPECT_DOUBLE_EQ(e.action(2)[7], (2.0 + w * 11.0) / (1.0 + w));
  EXPECT_DOUBLE_EQ(e.action(3)[0], 12.0);  // the first chunk ended at step 2
  EXPECT_EQ(e.kept(), 1u);
  EXPECT_THROW(e.action(4), std::logic_error);
  EXPECT_THROW(e.add(1, chunk(0.0, 3)), std::logic_error);
  ChunkEnsemble uniform(0.0);
  uniform.add(0, chunk(0.0, 4));
  uniform.add(2, chunk(6.0, 4));
  EXPECT_DOUBLE_EQ(uniform.action(3)[0], (3.0 + 7.0) / 2.0);
}

// The expert's chunks are its plan by time, so every chunk agrees on a step and ensembling them
// executes the same actions; a negative weight is refused.
TEST(ClosedLoop, EnsembledExpertRunsTheSameEpisode) {
  Server server([] { return make_builtin_policy("expert", 10); });
  const fs::path a = fresh_dir("plain_ens"), b = fresh_dir("ensembled");
  RolloutOptions o = options(server.url(), a, 1);
  o.tasks = {sim::TaskId::kT4};
  const auto plain = run_rollouts(o);
  o.out = b;
  o.replan = 1;
  o.ensemble = 0.01;
  const auto ens = run_rollouts(o);
  ASSERT_EQ(plain.episodes.size(), 1u);
  ASSERT_EQ(ens.episodes.size(), 1u);
  EXPECT_TRUE(plain.episodes[0].success);
  EXPECT_EQ(ens.episodes[0].success, plain.episodes[0].success);
  EXPECT_EQ(ens.episodes[0].steps, plain.episodes[0].steps);
  EXPECT_EQ(ens.episodes[0].requests, ens.episodes[0].steps);
  o.ensemble = -1.0;
  EXPECT_THROW(run_rollouts(o), UserError);
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(ClosedLoop, ZeroPolicyNeverSucceeds) {
  Server server([] { return make_builtin_policy("zero", 10); });
  const fs::path out = fresh_dir("zero");
  RolloutOptions o = options(server.url(), out, 1);
  o.replan = 10;
  const RolloutSummary s = run_rollouts(o);
  EXPECT_EQ(s.run, 6);
  EXPECT_EQ(s.errors, 0);
  EXPECT_EQ(s.successes, 0);
  for (const auto& e : s.episodes)
    EXPECT_EQ(e.steps, static_cast<int>(std::lround(sim::World::time_limit_s(e.task) * 15)));
  fs::remove_all(out);
}

// A policy that misbehaves in one way, per the observation's step.
class BadPolicy : public Policy {
 public:
  explicit BadPolicy(std::string mode) : mode_(std::move(mode)) {}
  nlohmann::json metadata() const override { return nlohmann::json::object(); }
  ActionChunk infer(const msgpack::object&) override {
    ActionChunk c;
    c.horizon = 4;
    c.dim = mode_ == "shape" ? 7 : 14;
    c.values.assign(static_cast<std::size_t>(c.horizon) * c.dim, 0.1f);
    if (mode_ == "nan") c.values[5] = std::nanf("");
    if (mode_ == "throw") throw UserError("policy exploded");
    if (mode_ == "slow") std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    return c;
  }

 private:
  std::string mode_;
};

TEST(ClosedLoop, ServerProblemsAreErrorRowsNotFailures) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"shape", "shape [4, 7]"}, {"nan", "not finite"}, {"throw", "policy exploded"}, {"slow", "no answer"}};
  for (const auto& [mode, expect] : cases) {
    Server server([m = mode] { return std::make_unique<BadPolicy>(m); });
    const fs::path out = fresh_dir("bad_" + mode);
    RolloutOptions o = options(server.url(), out, 2);
    o.tasks = {sim::TaskId::kT5};
    o.timeout_s = 0.5;
    const RolloutSummary s = run_rollouts(o);
    EXPECT_EQ(s.errors, 2) << mode;
    ASSERT_EQ(s.episodes.size(), 2u);
    EXPECT_NE(s.episodes[0].error.find(expect), std::string::npos) << mode << ": " << s.episodes[0].error;
    const analysis::CsvTable t = analysis::parse_csv_table(slurp(out / "rollouts.csv"), "csv");
    ASSERT_EQ(t.rows.size(), 2u);
    EXPECT_EQ(t.rows[0][5], "") << "an error has no success value";
    EXPECT_FALSE(t.rows[0][10].empty());
    EXPECT_THROW(analysis::read_rollouts_csv(out / "rollouts.csv"), UserError)
        << "errors only: nothing to count";
    fs::remove_all(out);
  }
}

TEST(ClosedLoop, ServerDownThenUpResumesWhereItStopped) {
  const fs::path out = fresh_dir("resume");
  RolloutOptions o = options("ws://127.0.0.1:1", out, 2);
  o.tasks = {sim::TaskId::kT6, sim::TaskId::kT5};
  o.on_error = OnError::kStop;
  EXPECT_THROW(run_rollouts(o), UserError);
  EXPECT_EQ(analysis::parse_csv_table(slurp(out / "rollouts.csv"), "csv").rows.size(), 1u);
  Server server([] { return make_builtin_policy("expert", 10); });
  o.server = server.url();
  o.on_error = OnError::kContinue;
  RolloutSummary s = run_rollouts(o);
  EXPECT_EQ(s.run, 4);
  EXPECT_EQ(s.successes, 4);
  s = run_rollouts(o);  // everything is there: nothing to run
  EXPECT_EQ(s.run, 0);
  EXPECT_EQ(s.skipped, 4);
  const auto rows = analysis::read_rollouts_csv(out / "rollouts.csv");
  EXPECT_EQ(rows.size(), 4u) << "the error row stays in the file and is not counted";
  fs::remove_all(out);
}

TEST(ClosedLoop, RefusesTrainingSeedsUnlessAllowed) {
  RolloutOptions o = options("ws://127.0.0.1:1", fresh_dir("seeds"), 1);
  o.seed = 5;
  try {
    run_rollouts(o);
    FAIL() << "a training seed was accepted";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("training seed"), std::string::npos) << e.what();
  }
}

TEST(ClosedLoop, RecordedExpertRolloutIsTheSimDataset) {
  Server server([] { return make_builtin_policy("expert", 10); });
  const fs::path out = fresh_dir("record");
  sim::SuiteOptions so;
  so.out = out / "sim";
  so.tasks = {sim::TaskId::kT5, sim::TaskId::kT2};
  so.episodes_per_task = 1;
  so.seed = 5;
  so.codec = io::VideoCodec::kH264;
  sim::write_suite(so);
  RolloutOptions o = options(server.url(), out / "rollouts", 1);
  o.tasks = so.tasks;
  o.seed = so.seed;
  o.allow_training_seeds = true;
  o.record_dir = out / "recorded";
  o.codec = io::VideoCodec::kH264;
  const RolloutSummary s = run_rollouts(o);
  ASSERT_EQ(s.successes, 2);
  const auto a = io::LeRobotDataset::open(so.out);
  const auto b = io::LeRobotDataset::open(o.record_dir);
  ASSERT_EQ(a.num_episodes(), b.num_episodes());
  ASSERT_EQ(a.total_frames(), b.total_frames());
  EXPECT_EQ(a.tasks(), b.tasks());
  for (std::int64_t e = 0; e < a.num_episodes(); ++e) {
    for (const char* key : {"observation.state", "action"})
      EXPECT_EQ(a.read_column(e, key).values, b.read_column(e, key).values) << key;
    for (const auto& cam : a.cameras()) {
      auto ra = a.open_video(e, cam.key), rb = b.open_video(e, cam.key);
      ImageRGB8 fa, fb;
      int n = 0;
      while (ra->next(fa)) {
        ASSERT_TRUE(rb->next(fb));
        ASSERT_EQ(fa.data, fb.data) << cam.key << " frame " << n;
        ++n;
      }
      EXPECT_FALSE(rb->next(fb));
      EXPECT_EQ(n, a.episode(e).length);
    }
  }
  fs::remove_all(out);
}

}  // namespace
}  // namespace gp::closedloop
