// The visuomotor policy: shapes and losses, training on a small sim suite (the loss falls,
// resume gives the uninterrupted weights), the runner, and the run served over the openpi
// protocol to the closed-loop rollout client.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "closedloop/policies.h"
#include "closedloop/policy_server.h"
#include "closedloop/rollout.h"
#include "core/error.h"
#include "core/json_file.h"
#include "policy/policy_attention.h"
#include "policy/policy_data.h"
#include "policy/policy_model.h"
#include "policy/policy_run.h"
#include "policy/policy_train.h"
#include "sim/suite.h"
#include "sim/world.h"

namespace fs = std::filesystem;

namespace gp::policy {
namespace {

fs::path tmp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("gp_policy_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

fs::path make_suite(const std::string& name, sim::TaskId task, int episodes, std::uint64_t seed,
                    int head_size = 224) {
  const fs::path d = tmp(name);
  sim::SuiteOptions so;
  so.out = d;
  so.tasks = {task};
  so.episodes_per_task = episodes;
  so.seed = seed;
  so.sim.head_size = head_size;
  sim::write_suite(so);
  return d;
}

// A 3-episode t6 suite (about 300 frames), made once.
const fs::path& suite() {
  static const fs::path dir = make_suite("suite", sim::TaskId::kT6, 3, 5);
  return dir;
}

TEST(PolicyModel, ShapesAttentionAndConfig) {
  PolicyConfig c;
  c.text_width = 32;
  torch::manual_seed(0);
  VisuomotorPolicy m(c);
  const int b = 2, g = c.grid();
  auto out = m->forward(torch::randint(0, 256, {b, 3, 224, 224}, torch::kUInt8),
                        torch::randint(0, 256, {b, 3, 96, 128}, torch::kUInt8),
                        torch::randint(0, 256, {b, 3, 96, 128}, torch::kUInt8), torch::randn({b, 14}),
                        torch::randn({b, 5, 32}),
                        torch::tensor({{1, 1, 1, 0, 0}, {1, 1, 1, 1, 1}}).to(torch::kBool));
  EXPECT_EQ(out.actions.sizes(), (std::vector<std::int64_t>{b, c.horizon, 14}));
  ASSERT_EQ(out.attention.sizes(), (std::vector<std::int64_t>{b, g * g}));
  for (int i = 0; i < b; ++i) EXPECT_NEAR(out.attention[i].sum().item<double>(), 1.0, 1e-5);
  EXPECT_EQ(PolicyConfig::from_json(c.to_json()).to_json(), c.to_json());
  EXPECT_THROW(PolicyConfig::from_json({{"head_size", 100}}), UserError);  // not a multiple of 16
  EXPECT_THROW(PolicyConfig::from_json({{"dim", -4}}), UserError);
}

// docs/policy.md's size, which bench/policy_ref.py's PyTorch network also has
// (tests/policy/test_policy_ref.py).
TEST(PolicyModel, DefaultPolicyHasTheDocumentedParameterCount) {
  PolicyConfig c;
  EXPECT_EQ(c.text_width, 64);
  VisuomotorPolicy m(c);
  std::int64_t n = 0;
  for (const auto& p : m->parameters()) n += p.numel();
  EXPECT_EQ(n, 2096540);
  // Without the FiLM field (a run.json written before it existed): that network, unconditioned.
  auto before_film = c.to_json();
  before_film.erase("film");
  EXPECT_EQ(PolicyConfig::from_json(before_film).film, PolicyConfig::Film::none);
  EXPECT_EQ(VisuomotorPolicy(PolicyConfig::from_json(before_film))->parameter_count(), 2084060);
  // Without the keypoint readouts either (a run.json written before them): the earliest network.
  auto legacy_json = before_film;
  legacy_json.erase("keypoints");
  legacy_json.erase("wrist_keypoints");
  const auto legacy = PolicyConfig::from_json(legacy_json);
  EXPECT_EQ(legacy.keypoints, 0);
  EXPECT_EQ(legacy.wrist_keypoints, 0);
  EXPECT_EQ(VisuomotorPolicy(legacy)->parameter_count(), 2004636);
  EXPECT_THROW(PolicyConfig::from_json({{"keypoints", -1}}), UserError);
}

// FiLM (config.film, both maps or the token map only): zero-initialised, the network computes what
// the unconditioned one with the same weights does; once its weights move, two instructions give
// the same images different head features, so different actions.
TEST(PolicyModel, FilmStartsAsTheUnconditionedNetworkAndThenConditionsOnTheInstruction) {
  using Film = PolicyConfig::Film;
  EXPECT_EQ(PolicyConfig::from_json({{"film", true}}).film, Film::both);
  EXPECT_EQ(PolicyConfig::from_json({{"film", false}}).film, Film::none);
  EXPECT_EQ(PolicyConfig::from_json({{"film", "tokens"}}).film, Film::tokens);
  EXPECT_THROW(PolicyConfig::from_json({{"film", 1}}), UserError);
  EXPECT_THROW(PolicyConfig::from_json({{"film", "keypoints"}}), UserError);
  for (const auto mode : {Film::both, Film::tokens}) {
    SCOPED_TRACE(film_name(mode));
    PolicyConfig c;
    c.text_width = 32;
    c.film = Film::none;
    torch::manual_seed(0);
    VisuomotorPolicy plain(c);
    c.film = mode;
    VisuomotorPolicy film(c);
    const int modulated = (mode == Film::both ? 32 : 0) + 64;
    EXPECT_EQ(film->parameter_count() - plain->parameter_count(), 64 * 2 * modulated + 2 * modulated);
    EXPECT_EQ(PolicyConfig::from_json(c.to_json()).film, mode);
    EXPECT_EQ(PolicyConfig::from_json(plain->config().to_json()).film, Film::none);
    {
      torch::NoGradGuard ng;
      const auto from = plain->named_parameters();
      for (auto& p : film->named_parameters())
        if (from.contains(p.key())) p.value().copy_(from[p.key()]);
    }
    plain->eval();
    film->eval();
    torch::manual_seed(1);
    const int b = 2;
    const auto head = torch::randint(0, 256, {1, 3, 224, 224}, torch::kUInt8).expand({b, 3, 224, 224});
    const auto left = torch::randint(0, 256, {1, 3, 96, 128}, torch::kUInt8).expand({b, 3, 96, 128});
    const auto right = torch::randint(0, 256, {1, 3, 96, 128}, torch::kUInt8).expand({b, 3, 96, 128});
    const auto state = torch::randn({1, 14}).expand({b, 14});
    const auto text = torch::randn({b, 5, 32});  // two instructions
    const auto mask = torch::ones({b, 5}, torch::kBool);
    torch::NoGradGuard ng;
    const auto a_plain = plain->forward(head, left, right, state, text, mask).actions;
    EXPECT_TRUE(
        torch::allclose(film->forward(head, left, right, state, text, mask).actions, a_plain, 1e-5, 1e-6));
    for (auto& p : film->named_parameters())
      if (p.key().rfind("film.", 0) == 0) p.value().normal_(0.0, 0.5);
    const auto a_film = film->forward(head, left, right, state, text, mask).actions;
    EXPECT_GT((a_film - a_plain).abs().max().item<double>(), 1e-3);
    // Only the instruction differs between the two rows; the unconditioned network's difference
    // comes through the attention and the pooled text alone, FiLM adds the head features'.
    const double d_plain = (a_plain[0] - a_plain[1]).abs().mean().item<double>();
    const double d_film = (a_film[0] - a_film[1]).abs().mean().item<double>();
    EXPECT_GT(d_film, d_plain);
  }
}

TEST(PolicyModel, SpatialSoftmaxIsEachChannelsExpectedCellCentre) {
  auto f = torch::zeros({1, 2, 4, 5});
  f[0][0][1][3] = 100.0;  // channel 0: all the mass on row 1, column 3
  const auto k = spatial_softmax(f);
  ASSERT_EQ(k.sizes(), (std::vector<std::int64_t>{1, 4}));
  EXPECT_NEAR(k[0][0].item<double>(), -1.0 + 3 * 0.5, 1e-5);        // x of channel 0
  EXPECT_NEAR(k[0][2].item<double>(), -1.0 + 1 * (2.0 / 3), 1e-5);  // y of channel 0
  EXPECT_NEAR(k[0][1].item<double>(), 0.0, 1e-6);                   // channel 1 uniform: the map's centre
  EXPECT_NEAR(k[0][3].item<double>(), 0.0, 1e-6);
  f = torch::zeros({1, 1, 3, 1});
  f[0][0][2][0] = 100.0;
  const auto column = spatial_softmax(f);
  EXPECT_NEAR(column[0][0].item<double>(), 0.0, 1e-6);  // a 1-wide axis
  EXPECT_NEAR(column[0][1].item<double>(), 1.0, 1e-5);
}

TEST(PolicyModel, Losses) {
  auto t = torch::softmax(torch::randn({3, 196}), 1);
  EXPECT_NEAR(attention_kl_loss(t, t).item<double>(), 0.0, 1e-6);
  auto u = torch::full({3, 196}, 1.0 / 196);
  const double kl = attention_kl_loss(u, t).item<double>();
  EXPECT_GT(kl, 0.0);
  // Zero rows (no valid gaze) are left out of the mean, not counted as zero KL.
  auto t2 = torch::cat({t, torch::zeros({2, 196})});
  auto u2 = torch::full({5, 196}, 1.0 / 196);
  EXPECT_NEAR(attention_kl_loss(u2, t2).item<double>(), kl, 1e-5);
  EXPECT_NEAR(chunk_l1_loss(torch::ones({2, 3}), torch::zeros({2, 3})).item<double>(), 1.0, 1e-7);
}

TEST(PolicyData, LoadsEveryFrameAndChunks) {
  LoadOptions lo;
  lo.gaze_grid = 14;
  const auto d = load_policy_data(suite(), lo);
  ASSERT_EQ(d.episodes.size(), 3u);
  std::int64_t n = 0;
  for (const auto& e : d.episodes) {
    EXPECT_EQ(e.task, "t6");
    EXPECT_EQ(e.first, n);
    n += e.length;
  }
  EXPECT_EQ(d.frames(), n);
  EXPECT_EQ(d.head.sizes(), (std::vector<std::int64_t>{n, 3, 224, 224}));
  EXPECT_EQ(d.left.sizes(), (std::vector<std::int64_t>{n, 3, 96, 128}));
  // Gaze targets: rows sum to 1 where the tracker had a sample, 0 elsewhere; most rows have one.
  auto mass = d.gaze_target.sum(1);
  const auto ones = (mass - 1.0).abs().lt(1e-4).sum().item<std::int64_t>();
  const auto zeros = mass.abs().lt(1e-9).sum().item<std::int64_t>();
  EXPECT_EQ(ones + zeros, n);
  EXPECT_GT(ones, n * 8 / 10);
  // The chunk past the episode's end repeats its last action.
  const auto& e = d.episodes[0];
  const auto rows = chunk_rows(d, 5);
  const std::int64_t last = e.first + e.length - 1;
  EXPECT_EQ(rows[last - 1][0].item<std::int64_t>(), last - 1);
  EXPECT_EQ(rows[last - 1][1].item<std::int64_t>(), last);
  EXPECT_EQ(rows[last - 1][4].item<std::int64_t>(), last);
  EXPECT_EQ(rows[e.first][4].item<std::int64_t>(), e.first + 4);
  EXPECT_THROW(
      {
        LoadOptions bad;
        bad.tasks = {"t3"};
        load_policy_data(suite(), bad);
      },
      UserError);
}

// Frame stride 3: images only for frames 0, 3, 6, ... of each episode, the same pixels as the
// stride-1 load; state, action and gaze stay per frame.
TEST(PolicyData, FrameStrideKeepsEveryKthFramesImages) {
  const auto all = load_policy_data(suite());
  LoadOptions lo;
  lo.frame_stride = 3;
  const auto d = load_policy_data(suite(), lo);
  EXPECT_EQ(d.frame_stride, 3);
  EXPECT_EQ(d.frames(), all.frames());
  EXPECT_TRUE(torch::equal(d.action, all.action));
  std::int64_t kept = 0;
  for (const auto& e : d.episodes) {
    for (std::int64_t t = 0; t < e.length; ++t) {
      const std::int64_t r = d.image_row[e.first + t].item<std::int64_t>();
      if (t % 3 != 0) {
        EXPECT_EQ(r, -1);
        continue;
      }
      EXPECT_EQ(r, kept);
      ++kept;
      if (t % 9 == 0) {
        EXPECT_TRUE(torch::equal(d.head[r], all.head[e.first + t])) << t;
        EXPECT_TRUE(torch::equal(d.right[r], all.right[e.first + t])) << t;
      }
    }
  }
  EXPECT_EQ(d.head.size(0), kept);
  EXPECT_EQ(d.left.size(0), kept);
  LoadOptions bad;
  bad.frame_stride = 0;
  EXPECT_THROW(load_policy_data(suite(), bad), UserError);
  // Images beyond the memory limit are refused before anything is decoded, naming the sizes.
  LoadOptions tight;
  tight.memory_limit = 1000000;
  try {
    load_policy_data(suite(), tight);
    ADD_FAILURE() << "no error";
  } catch (const UserError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("frame stride 1"), std::string::npos) << m;
    EXPECT_NE(m.find("the limit is 0.0 GB"), std::string::npos) << m;
  }
  tight.frame_stride = 3;
  tight.memory_limit = static_cast<std::uint64_t>(kept) * 3 * (224 * 224 + 2 * 128 * 96);
  EXPECT_EQ(load_policy_data(suite(), tight).head.size(0), kept);
}

TEST(PolicyData, SeveralDatasetsLoadAsOne) {
  const fs::path other = make_suite("other", sim::TaskId::kT5, 2, 6);
  LoadOptions lo;
  lo.frame_stride = 2;
  const auto a = load_policy_data(suite(), lo);
  const auto b = load_policy_data(other, lo);
  const auto both = load_policy_data(std::vector<fs::path>{suite(), other}, lo);
  ASSERT_EQ(both.episodes.size(), a.episodes.size() + b.episodes.size());
  EXPECT_EQ(both.frames(), a.frames() + b.frames());
  EXPECT_EQ(both.head.size(0), a.head.size(0) + b.head.size(0));
  for (std::size_t i = 0; i < both.episodes.size(); ++i) {
    const bool second = i >= a.episodes.size();
    const auto& e = both.episodes[i];
    const auto& alone = second ? b : a;
    const auto& f = alone.episodes[second ? i - a.episodes.size() : i];
    EXPECT_EQ(e.source, second ? 1 : 0);
    EXPECT_EQ(e.episode_index, f.episode_index);
    EXPECT_EQ(e.task, f.task);
    EXPECT_TRUE(
        torch::equal(both.action.narrow(0, e.first, e.length), alone.action.narrow(0, f.first, f.length)));
    const auto row = both.image_row[e.first + 2].item<std::int64_t>();
    const auto alone_row = alone.image_row[f.first + 2].item<std::int64_t>();
    EXPECT_TRUE(torch::equal(both.head[row], alone.head[alone_row])) << i;
    EXPECT_TRUE(torch::equal(both.left[row], alone.left[alone_row])) << i;
    EXPECT_EQ(both.instructions[static_cast<std::size_t>(
                  both.frame_instruction[static_cast<std::size_t>(e.first)])],
              f.instruction);
  }
  // Another head size is refused, naming the dataset.
  const fs::path small_head = make_suite("small_head", sim::TaskId::kT5, 2, 6, 112);
  try {
    load_policy_data(std::vector<fs::path>{suite(), small_head});
    ADD_FAILURE() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find(small_head.string()), std::string::npos) << e.what();
  }
  fs::remove_all(other);
  fs::remove_all(small_head);
}

PolicyTrainOptions small(const fs::path& out, int epochs) {
  PolicyTrainOptions o;
  o.dataset = suite();
  o.out = out;
  o.epochs = epochs;
  o.batch_size = 16;
  o.warmup_steps = 5;
  o.val_fraction = 0.34;
  o.aux_gaze_weight = 0.5;
  o.seed = 3;
  return o;
}

TEST(PolicyTrain, LossFallsAndResumeMatchesAnUninterruptedRun) {
  const auto a = tmp("a"), b = tmp("b");
  const auto ra = train_policy(small(a, 8));
  EXPECT_EQ(ra.epochs_done, 8);
  // metrics: the L1 of the last epoch is below that of the first steps
  std::ifstream in(a / "metrics.jsonl");
  std::string line;
  std::vector<double> step_l1, epoch_l1;
  bool has_kl = false;
  while (std::getline(in, line)) {
    auto j = nlohmann::json::parse(line);
    if (j["kind"] == "step") {
      step_l1.push_back(j["l1"]);
      has_kl = has_kl || j.contains("kl");
    }
    if (j["kind"] == "epoch") epoch_l1.push_back(j["train_l1"]);
  }
  ASSERT_EQ(epoch_l1.size(), 8u);
  EXPECT_TRUE(has_kl);
  EXPECT_LT(epoch_l1.back(), epoch_l1.front() * 0.9);
  EXPECT_TRUE(gp::read_json_file(a / "run.json").contains("done"));

  auto o = small(b, 8);
  o.stop_after_epochs = 3;
  train_policy(o);
  EXPECT_FALSE(gp::read_json_file(b / "run.json").contains("done"));
  o.stop_after_epochs = 0;
  o.resume = true;
  const auto rb = train_policy(o);
  EXPECT_EQ(rb.epochs_done, 8);
  EXPECT_EQ(rb.steps, ra.steps);
  VisuomotorPolicy ma(PolicyConfig::from_json(gp::read_json_file(a / "run.json")["config"]));
  VisuomotorPolicy mb(PolicyConfig::from_json(gp::read_json_file(b / "run.json")["config"]));
  load_policy_weights(ma, a / "checkpoint" / "model.pt");
  load_policy_weights(mb, b / "checkpoint" / "model.pt");
  auto pa = ma->named_parameters(), pb = mb->named_parameters();
  for (const auto& item : pa) EXPECT_TRUE(torch::equal(item.value(), pb[item.key()])) << item.key();
  fs::remove_all(b);
}

// Random-shift augmentation is active (weights differ from an unshifted run) and reproducible
// across a resume (the offsets come from the seed and the step).
TEST(PolicyTrain, AugmentationChangesTrainingAndResumesExactly) {
  const auto a = tmp("aug_a"), b = tmp("aug_b"), c = tmp("aug_c");
  auto oa = small(a, 3);
  oa.augment_shift = 3;
  train_policy(oa);
  EXPECT_EQ(gp::read_json_file(a / "run.json")["train"]["augment_shift"], 3);
  auto ob = oa;
  ob.out = b;
  ob.stop_after_epochs = 1;
  train_policy(ob);
  ob.stop_after_epochs = 0;
  ob.resume = true;
  train_policy(ob);
  auto oc = small(c, 3);
  train_policy(oc);
  auto load = [](const fs::path& run) {
    VisuomotorPolicy m(PolicyConfig::from_json(gp::read_json_file(run / "run.json")["config"]));
    load_policy_weights(m, run / "checkpoint" / "model.pt");
    return m;
  };
  auto ma = load(a), mb = load(b), mc = load(c);
  auto pa = ma->named_parameters(), pb = mb->named_parameters(), pc = mc->named_parameters();
  bool differs = false;
  for (const auto& item : pa) {
    EXPECT_TRUE(torch::equal(item.value(), pb[item.key()])) << item.key();
    differs = differs || !torch::equal(item.value(), pc[item.key()]);
  }
  EXPECT_TRUE(differs);
  for (const auto& d : {a, b, c}) fs::remove_all(d);
}

// With a frame stride an epoch has a third of the steps; the stride is recorded, and a resume
// with another stride is refused.
TEST(PolicyTrain, FrameStrideTrainsOnEveryKthFrame) {
  const auto a = tmp("stride_a"), b = tmp("stride_b");
  auto oa = small(a, 1);
  const auto ra = train_policy(oa);
  auto ob = small(b, 1);
  ob.frame_stride = 3;
  const auto rb = train_policy(ob);
  EXPECT_EQ(gp::read_json_file(b / "run.json")["train"]["frame_stride"], 3);
  EXPECT_GE(rb.steps, 1);
  EXPECT_LE(rb.steps, (ra.steps + 2) / 3 + 1);
  EXPECT_LT(rb.steps, ra.steps);
  ob.resume = true;
  ob.frame_stride = 2;
  ob.epochs = 2;
  EXPECT_THROW(train_policy(ob), UserError);
  for (const auto& d : {a, b}) fs::remove_all(d);
}

TEST(PolicyRun, ActsAndIsServedOverTheProtocol) {
  const auto run = tmp("run");
  train_policy(small(run, 1));
  ASSERT_TRUE(PolicyRunner::is_policy_run(run));
  auto r = PolicyRunner::load(run);
  sim::World w(sim::TaskId::kT6, 11);
  const auto obs = w.observe();
  PolicyInput in;
  in.head = obs.images.head.view();
  in.left = obs.images.left_wrist.view();
  in.right = obs.images.right_wrist.view();
  for (int k = 0; k < 14; ++k)
    in.state[static_cast<std::size_t>(k)] = static_cast<float>(obs.state[static_cast<std::size_t>(k)]);
  in.instruction = obs.instruction;
  const auto a = r->act(in);
  ASSERT_EQ(a.size(), static_cast<std::size_t>(r->horizon() * 14));
  for (float v : a) EXPECT_TRUE(std::isfinite(v));
  EXPECT_EQ(r->last_attention().size(), 196u);
  in.instruction = "a new instruction the policy never saw";
  EXPECT_EQ(r->act(in).size(), a.size());
  ImageRGB8 small_head(112, 112);
  in.head = small_head.view();
  EXPECT_THROW(r->act(in), UserError);
  EXPECT_FALSE(PolicyRunner::is_policy_run(suite()));
  EXPECT_THROW(PolicyRunner::load(suite()), UserError);

  closedloop::PolicyServerOptions po;
  po.port = 0;
  po.make_policy = closedloop::make_policy_factory(run.string(), 10);
  closedloop::PolicyServer server(std::move(po));
  std::thread t([&] { server.run(); });
  closedloop::RolloutOptions ro;
  ro.server = "ws://127.0.0.1:" + std::to_string(server.port());
  ro.tasks = {sim::TaskId::kT6};
  ro.episodes = 2;
  ro.out = run / "rollouts";
  ro.method = "tiny";
  const auto s = closedloop::run_rollouts(ro);
  server.stop();
  t.join();
  EXPECT_EQ(s.run, 2);
  EXPECT_EQ(s.errors, 0);
  for (const auto& e : s.episodes) EXPECT_GT(e.requests, 0);
}

// The attention analysis scores every kept frame with a tracker sample, and for one frame its
// numbers are the policy's own attention map against the gaze target, computed here again.
TEST(PolicyAttention, ScoresTheKeptFramesWithGazeAsThePolicysOwnMap) {
  const auto run = tmp("attention");
  train_policy(small(run, 1));
  auto runner = PolicyRunner::load(run);
  GazeAttentionOptions o;
  o.dataset = suite();
  o.frame_stride = 10;
  o.max_frames_per_task = 100000;
  const auto all = gaze_attention(*runner, o);
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].task, "t6");
  LoadOptions lo;
  lo.gaze_grid = 14;
  lo.frame_stride = 10;
  const auto d = load_policy_data(suite(), lo);
  const auto mass = d.gaze_target.sum(1);
  int expected = 0;
  std::int64_t first = -1;
  for (std::int64_t f = 0; f < d.frames(); ++f)
    if (d.image_row[f].item<std::int64_t>() >= 0 && mass[f].item<float>() > 0) {
      ++expected;
      if (first < 0) first = f;
    }
  EXPECT_EQ(all[0].frames, expected);
  EXPECT_GT(expected, 10);
  EXPECT_DOUBLE_EQ(all[0].overlap_chance, 1.0 / 196);
  EXPECT_GT(all[0].near_chance, 0.0);
  EXPECT_LE(all[0].near_chance, 9.0 / 196 + 1e-12);
  EXPECT_GT(all[0].overlap, 0.0);
  EXPECT_LT(all[0].near_mass, 1.0);

  o.max_frames_per_task = 1;
  const auto one = gaze_attention(*runner, o);
  ASSERT_EQ(one[0].frames, 1);
  auto hwc = [](const torch::Tensor& chw) { return chw.permute({1, 2, 0}).contiguous(); };
  const std::int64_t row = d.image_row[first].item<std::int64_t>();
  const auto h = hwc(d.head[row]), l = hwc(d.left[row]), r = hwc(d.right[row]);
  PolicyInput in;
  in.head = ConstImageView(h.data_ptr<std::uint8_t>(), 224, 224, 224 * 3);
  in.left = ConstImageView(l.data_ptr<std::uint8_t>(), 128, 96, 128 * 3);
  in.right = ConstImageView(r.data_ptr<std::uint8_t>(), 128, 96, 128 * 3);
  for (int k = 0; k < 14; ++k) in.state[static_cast<std::size_t>(k)] = d.state[first][k].item<float>();
  in.instruction =
      d.instructions[static_cast<std::size_t>(d.frame_instruction[static_cast<std::size_t>(first)])];
  runner->act(in);
  const auto a = torch::tensor(runner->last_attention());
  const auto t = d.gaze_target[first];
  EXPECT_NEAR(one[0].overlap, (a * t).sum().item<float>(), 1e-5);
  const auto peak = t.argmax().item<std::int64_t>();
  const auto grid = a.view({14, 14});
  const std::int64_t py = peak / 14, px = peak % 14;
  const auto block = grid.slice(0, std::max<std::int64_t>(0, py - 1), std::min<std::int64_t>(14, py + 2))
                         .slice(1, std::max<std::int64_t>(0, px - 1), std::min<std::int64_t>(14, px + 2));
  EXPECT_NEAR(one[0].near_mass, block.sum().item<float>(), 1e-5);
  EXPECT_DOUBLE_EQ(one[0].near_chance, static_cast<double>(block.numel()) / 196);

  // Two policies over one decoding: each gets what it gets alone (the same policy twice, so a
  // mix-up of their sums would double the frames).
  auto twin = PolicyRunner::load(run);
  o.max_frames_per_task = 7;
  const auto alone = gaze_attention(*runner, o);
  const auto both = gaze_attention(std::vector<PolicyRunner*>{runner.get(), twin.get()}, o);
  ASSERT_EQ(both.size(), 2u);
  for (const auto& per_policy : both) {
    ASSERT_EQ(per_policy.size(), alone.size());
    EXPECT_EQ(per_policy[0].task, alone[0].task);
    EXPECT_EQ(per_policy[0].frames, 7);
    EXPECT_NEAR(per_policy[0].overlap, alone[0].overlap, 1e-9);
    EXPECT_NEAR(per_policy[0].near_mass, alone[0].near_mass, 1e-9);
    EXPECT_NEAR(per_policy[0].near_chance, alone[0].near_chance, 1e-12);
  }

  o.frame_stride = 0;
  EXPECT_THROW(gaze_attention(*runner, o), UserError);
  EXPECT_THROW(gaze_attention(std::vector<PolicyRunner*>{}, o), UserError);
  fs::remove_all(run);
}

}  // namespace
}  // namespace gp::policy
