#include <gtest/gtest.h>
#include <torch/torch.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

#include "core/error.h"
#include "core/json_file.h"
#include "model/predictor_run.h"
#include "train/data.h"
#include "train/encoder_choice.h"
#include "train/evaluate.h"
#include "train/feature_cache.h"
#include "train/synthetic_source.h"
#include "train/trainer.h"

namespace gp::train {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  auto d = fs::temp_directory_path() / ("gp_test_train_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TrainOptions small_options(const fs::path& out, const fs::path& cache) {
  TrainOptions o;
  o.out = out;
  o.cache_dir = cache;
  o.epochs = 3;
  o.batch_size = 16;
  o.lr = 2e-3;
  o.warmup_steps = 2;
  o.sigma = 16;
  o.seed = 7;
  // A small head with a 56x56 output grid keeps the test fast; sigma is in its cells.
  o.sigma = 4;
  o.predictor.fusion_dim = 16;
  o.predictor.cond_ffn = 32;
  o.predictor.fusion_ffn = 32;
  o.predictor.upsampler_channels = {8, 4};
  o.encoder_json = {{"kind", "tiny"}};
  return o;
}

std::vector<nlohmann::json> epoch_lines(const fs::path& metrics) {
  std::ifstream in(metrics);
  std::vector<nlohmann::json> out;
  std::string line;
  while (std::getline(in, line)) {
    auto j = nlohmann::json::parse(line);
    if (j["kind"] == "epoch") out.push_back(j);
  }
  return out;
}

TEST(TrainData, SplitIsStratifiedSeededAndDisjoint) {
  SyntheticSource src(5, 30, 64);
  auto a = split_episodes(src.episodes(), 0.2, 1);
  auto b = split_episodes(src.episodes(), 0.2, 1);
  EXPECT_EQ(a.train, b.train);
  EXPECT_EQ(a.val.size(), 2u);  // one per task
  std::map<std::string, int> val_tasks;
  for (auto v : a.val) ++val_tasks[src.episode(v).task];
  EXPECT_EQ(val_tasks["a"], 1);
  EXPECT_EQ(val_tasks["b"], 1);
  for (auto v : a.val) EXPECT_EQ(std::count(a.train.begin(), a.train.end(), v), 0);
  EXPECT_EQ(a.train.size() + a.val.size(), 10u);
}

TEST(TrainData, TestSplitIsHeldOutPerTaskAndLeavesValidationAsItWas) {
  SyntheticSource src(6, 30, 64);  // 6 episodes of each of 2 tasks
  const auto plain = split_episodes(src.episodes(), 1.0 / 6.0, 4);
  const auto s = split_episodes(src.episodes(), 1.0 / 6.0, 4, 1.0 / 3.0);
  EXPECT_TRUE(plain.test.empty());
  EXPECT_EQ(s.val, plain.val);
  std::map<std::string, int> val_tasks, test_tasks;
  for (auto v : s.val) ++val_tasks[src.episode(v).task];
  for (auto t : s.test) ++test_tasks[src.episode(t).task];
  EXPECT_EQ(val_tasks, (std::map<std::string, int>{{"a", 1}, {"b", 1}}));
  EXPECT_EQ(test_tasks, (std::map<std::string, int>{{"a", 2}, {"b", 2}}));
  std::vector<std::int64_t> all = s.train;
  all.insert(all.end(), s.val.begin(), s.val.end());
  all.insert(all.end(), s.test.begin(), s.test.end());
  std::sort(all.begin(), all.end());
  EXPECT_EQ(std::adjacent_find(all.begin(), all.end()), all.end());  // disjoint
  EXPECT_EQ(all.size(), 12u);
  // Training keeps an episode even when the fractions ask for everything.
  const auto greedy = split_episodes(src.episodes(), 0.5, 4, 0.9);
  for (const auto& task : {"a", "b"})
    EXPECT_EQ(std::count_if(greedy.train.begin(), greedy.train.end(),
                            [&](std::int64_t e) { return src.episode(e).task == task; }),
              1);
  // JSON round trip; a split written before "test" existed reads as having none.
  const auto back = Split::from_json(s.to_json());
  EXPECT_EQ(back.train, s.train);
  EXPECT_EQ(back.val, s.val);
  EXPECT_EQ(back.test, s.test);
  auto old = s.to_json();
  old.erase("test");
  EXPECT_TRUE(Split::from_json(old).test.empty());
  EXPECT_EQ(&s.named("test"), &s.test);
  EXPECT_THROW(s.named("validation"), UserError);
}

TEST(TrainData, TimestepsScaleWithLength) {
  EXPECT_EQ(timesteps_for_length(10), 10);
  EXPECT_EQ(timesteps_for_length(225), 25);
  EXPECT_EQ(timesteps_for_length(600), 40);
  EXPECT_EQ(timesteps_for_length(2000), 80);
  EXPECT_EQ(window_frames(1, 3), (std::vector<std::int64_t>{0, 0, 1}));
  EXPECT_EQ(window_frames(5, 3), (std::vector<std::int64_t>{3, 4, 5}));
}

TEST(TrainData, SamplerBalancesTasks) {
  // Task "a" has 4x the samples of task "b"; draws should still be ~50/50.
  std::vector<Sample> samples;
  std::vector<std::string> tasks;
  for (int i = 0; i < 400; ++i) {
    samples.push_back({0, i});
    tasks.push_back("a");
  }
  for (int i = 0; i < 100; ++i) {
    samples.push_back({1, i});
    tasks.push_back("b");
  }
  TaskBalancedSampler s(samples, tasks, 3);
  auto order = s.epoch_order(0, 20000);
  int b = 0;
  for (auto i : order) b += tasks[i] == "b";
  EXPECT_NEAR(b / 20000.0, 0.5, 0.02);
  EXPECT_EQ(order, s.epoch_order(0, 20000));
  EXPECT_NE(order, s.epoch_order(1, 20000));
}

TEST(FeatureCache, ReusedAcrossInstancesAndInvalidatedOnChange) {
  auto dir = fresh_dir("cache");
  auto enc = model::FrozenEncoders::make_tiny(1, torch::kCPU);
  SyntheticSource src(1, 20, 64);
  torch::Tensor first;
  {
    FeatureCache c(dir, enc, src);
    first = c.get(0, {0, 3, 3, 7});
    EXPECT_EQ(first.sizes(), (std::vector<int64_t>{4, 196, 128}));
    EXPECT_EQ(c.frames_computed(), 3);
    EXPECT_TRUE(torch::equal(first[1], first[2]));
    EXPECT_TRUE(torch::allclose(first, encode_frames_uncached(enc, src, 0, {0, 3, 3, 7}), 1e-2, 1e-2));
  }
  {
    FeatureCache c(dir, enc, src);
    const int reads_before = src.reads;
    auto again = c.get(0, {7, 0});
    EXPECT_EQ(c.frames_computed(), 0);
    EXPECT_EQ(c.frames_loaded(), 3);
    EXPECT_EQ(src.reads, reads_before);
    EXPECT_TRUE(torch::equal(again[0], first[3]));
    c.get(0, {1});  // grows the file
    EXPECT_EQ(c.frames_computed(), 1);
  }
  SyntheticSource changed(1, 20, 64, "synthetic-v2");
  {
    FeatureCache c(dir, enc, changed);
    c.get(0, {0, 3});
    EXPECT_EQ(c.frames_computed(), 2);  // dataset identity changed -> recomputed
  }
  auto other_enc = model::FrozenEncoders::make_tiny(2, torch::kCPU);
  {
    FeatureCache c(dir, other_enc, src);
    c.get(0, {0});
    EXPECT_EQ(c.frames_computed(), 1);  // encoder changed -> recomputed
  }
  fs::remove_all(dir);
}

TEST(Trainer, LossDecreasesOnSyntheticData) {
  auto dir = fresh_dir("loss");
  auto enc = model::FrozenEncoders::make_tiny(1, torch::kCPU);
  SyntheticSource src(3, 26, 112);
  auto o = small_options(dir / "run", dir / "cache");
  o.epochs = 5;
  auto r = train_predictor(src, enc, o);
  EXPECT_EQ(r.epochs_done, 5);
  auto lines = epoch_lines(dir / "run" / "metrics.jsonl");
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_LT(lines.back()["train_loss"].get<double>(), lines.front()["train_loss"].get<double>() - 0.05);
  EXPECT_TRUE(fs::exists(dir / "run" / "model.pt"));
  auto run = read_json_file(dir / "run" / "run.json");
  EXPECT_EQ(run["split"]["val"].size(), 2u);
  fs::remove_all(dir);
}

// The readout's alpha is the grid's argmin of validation L2, and that L2 is what evaluation
// (a separate code path: the EMA inside predict_episode) measures at the chosen alpha; the test
// split is what `split = "test"` scores.
TEST(Trainer, ReadoutAlphaIsChosenOnValidationAndTestIsScoredApart) {
  auto dir = fresh_dir("readout");
  SyntheticSource src(6, 26, 112);
  auto o = small_options(dir / "run", dir / "cache");
  std::unique_ptr<model::FrozenEncoders> tiny;
  o.encoder_json = prepare_encoders({"", "tiny", false}, dir / "run", torch::kCPU, tiny);
  o.epochs = 2;
  o.val_fraction = 1.0 / 6.0;
  o.test_fraction = 1.0 / 6.0;
  train_predictor(src, *tiny, o);
  auto run = model::load_predictor_run(dir / "run", torch::kCPU);
  const auto split = Split::from_json(run.run.at("split"));
  ASSERT_EQ(split.test.size(), 2u);
  const auto readout = select_readout(run, src, dir / "cache");
  EXPECT_EQ(read_json_file(dir / "run" / "run.json")["readout"], readout);
  const auto l2 = readout.at("val_l2_2160").get<std::vector<double>>();
  ASSERT_EQ(l2.size(), std::size(kReadoutAlphaGrid));
  const auto best = std::min_element(l2.begin(), l2.end()) - l2.begin();
  EXPECT_DOUBLE_EQ(readout.at("ema_alpha").get<double>(), kReadoutAlphaGrid[best]);
  EXPECT_GT(*std::max_element(l2.begin(), l2.end()), l2[static_cast<std::size_t>(best)]);
  EvalOptions eo;
  eo.cache_dir = dir / "cache";
  eo.write_samples = false;
  eo.out_json = dir / "val.json";
  const auto val = evaluate_predictor(run, src, eo);
  EXPECT_DOUBLE_EQ(val.at("ema_alpha").get<double>(), readout.at("ema_alpha").get<double>());
  EXPECT_NEAR(val.at("mean").at("l2_2160").get<double>(), l2[static_cast<std::size_t>(best)], 1e-6);
  eo.split = "test";
  eo.out_json = dir / "test.json";
  const auto test = evaluate_predictor(run, src, eo);
  EXPECT_EQ(test.at("split"), "test");
  EXPECT_EQ(test.at("episodes").get<std::vector<std::int64_t>>(), split.test);
  eo.split = "train";
  EXPECT_THROW(evaluate_predictor(run, src, eo), UserError);
  // A run without a test split says so instead of scoring nothing.
  auto o2 = small_options(dir / "run2", dir / "cache");
  o2.encoder_json = prepare_encoders({"", "tiny", false}, dir / "run2", torch::kCPU, tiny);
  o2.epochs = 1;
  train_predictor(src, *tiny, o2);
  auto run2 = model::load_predictor_run(dir / "run2", torch::kCPU);
  eo.split = "test";
  try {
    evaluate_predictor(run2, src, eo);
    ADD_FAILURE() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("--test-fraction"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

// Label gpu (ctest test_train_gpu): a few training steps on CUDA decrease the loss. Skipped
// without a device unless GP_REQUIRE_GPU is set.
TEST(TrainerGpu, CudaStepsDecreaseTheLoss) {
  if (!torch::cuda::is_available()) {
    if (std::getenv("GP_REQUIRE_GPU") != nullptr) FAIL() << "GP_REQUIRE_GPU is set but CUDA is not available";
    GTEST_SKIP() << "no CUDA device";
  }
  auto dir = fresh_dir("cuda_loss");
  auto enc = model::FrozenEncoders::make_tiny(1, torch::kCUDA);
  SyntheticSource src(3, 26, 112);
  auto o = small_options(dir / "run", dir / "cache");
  o.epochs = 5;
  auto r = train_predictor(src, enc, o);
  EXPECT_EQ(r.epochs_done, 5);
  auto lines = epoch_lines(dir / "run" / "metrics.jsonl");
  ASSERT_EQ(lines.size(), 5u);
  std::printf("CUDA train loss: epoch 1 %.4f, epoch 5 %.4f\n", lines.front()["train_loss"].get<double>(),
              lines.back()["train_loss"].get<double>());
  EXPECT_LT(lines.back()["train_loss"].get<double>(), lines.front()["train_loss"].get<double>() - 0.05);
  fs::remove_all(dir);
}

TEST(Trainer, ResumeEqualsUninterrupted) {
  auto dir = fresh_dir("resume");
  auto enc = model::FrozenEncoders::make_tiny(1, torch::kCPU);
  SyntheticSource src(2, 26, 64);
  auto full = small_options(dir / "full", dir / "cache");
  train_predictor(src, enc, full);
  auto part = small_options(dir / "part", dir / "cache");
  part.stop_after_epochs = 1;
  auto r1 = train_predictor(src, enc, part);
  EXPECT_EQ(r1.epochs_done, 1);
  part.stop_after_epochs = 0;
  part.resume = true;
  auto r2 = train_predictor(src, enc, part);
  EXPECT_EQ(r2.epochs_done, 3);
  EXPECT_EQ(r2.frames_computed, 0);  // all features came from the cache
  for (const char* f : {"model.pt", "checkpoint/head.pt"}) {
    model::GazePredictor a(
        model::PredictorConfig::from_json(read_json_file(dir / "full" / "run.json")["predictor"]));
    model::GazePredictor b(
        model::PredictorConfig::from_json(read_json_file(dir / "part" / "run.json")["predictor"]));
    model::load_predictor_weights(a, dir / "full" / f);
    model::load_predictor_weights(b, dir / "part" / f);
    auto pa = a->parameters(), pb = b->parameters();
    for (std::size_t i = 0; i < pa.size(); ++i)
      EXPECT_TRUE(torch::equal(pa[i], pb[i])) << f << " param " << i;
  }
  auto la = epoch_lines(dir / "full" / "metrics.jsonl"), lb = epoch_lines(dir / "part" / "metrics.jsonl");
  ASSERT_EQ(la.size(), lb.size());
  for (std::size_t i = 0; i < la.size(); ++i) EXPECT_EQ(la[i]["val_loss"], lb[i]["val_loss"]);
  fs::remove_all(dir);
}

TEST(Trainer, CounterfactualInstructionLoss) {
  const int n = 8;
  auto target = torch::zeros({2, n * n});
  target[0][3 * n + 3] = 1.0;
  target[1][5 * n + 1] = 1.0;
  auto on = torch::full({2, n, n}, -30.0);
  on[0][3][3] = 30.0;
  on[1][5][1] = 30.0;
  EXPECT_GT(counterfactual_instruction_loss(on, target).item<double>(), 10.0);
  auto off = torch::full({2, n, n}, -30.0);
  off[0][6][6] = 30.0;
  off[1][0][0] = 30.0;
  EXPECT_LT(counterfactual_instruction_loss(off, target).item<double>(), 1e-6);
  const double uniform = counterfactual_instruction_loss(torch::zeros({2, n, n}), target).item<double>();
  EXPECT_NEAR(uniform, -std::log1p(-1.0 / (n * n)), 1e-6);
}

TEST(Trainer, InstructionContrastIsLoggedAndResumable) {
  auto dir = fresh_dir("contrast");
  auto enc = model::FrozenEncoders::make_tiny(1, torch::kCPU);
  SyntheticSource src(4, 26, 64, "synthetic-two-instructions", true);
  auto full = small_options(dir / "full", dir / "cache");
  full.instruction_contrast = 1.0;
  train_predictor(src, enc, full);
  std::ifstream in(dir / "full" / "metrics.jsonl");
  std::string line;
  int steps = 0, with_contrast = 0;
  while (std::getline(in, line)) {
    auto j = nlohmann::json::parse(line);
    if (j["kind"] != "step") continue;
    ++steps;
    if (j.contains("contrast")) {
      ++with_contrast;
      EXPECT_GE(j["contrast"].get<double>(), 0.0);
    }
  }
  EXPECT_GT(steps, 0);
  EXPECT_GT(with_contrast, steps / 2);  // task "a" is half of every balanced batch
  EXPECT_EQ(read_json_file(dir / "full" / "run.json")["optim"]["instruction_contrast"], 1.0);

  auto part = small_options(dir / "part", dir / "cache");
  part.instruction_contrast = 1.0;
  part.stop_after_epochs = 1;
  train_predictor(src, enc, part);
  part.stop_after_epochs = 0;
  part.resume = true;
  train_predictor(src, enc, part);
  model::GazePredictor a(
      model::PredictorConfig::from_json(read_json_file(dir / "full" / "run.json")["predictor"]));
  model::GazePredictor b(
      model::PredictorConfig::from_json(read_json_file(dir / "part" / "run.json")["predictor"]));
  model::load_predictor_weights(a, dir / "full" / "model.pt");
  model::load_predictor_weights(b, dir / "part" / "model.pt");
  auto pa = a->parameters(), pb = b->parameters();
  for (std::size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::equal(pa[i], pb[i])) << "param " << i;

  auto plain = small_options(dir / "plain", dir / "cache");
  train_predictor(src, enc, plain);
  std::ifstream pin(dir / "plain" / "metrics.jsonl");
  while (std::getline(pin, line)) EXPECT_FALSE(nlohmann::json::parse(line).contains("contrast"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace gp::train
