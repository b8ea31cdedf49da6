#include "train/trainer.h"

#include <ATen/autocast_mode.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numbers>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/heatmap.h"
#include "core/json_file.h"
#include "core/progress.h"
#include "core/version.h"
#include "model/text_batch.h"
#include "train/checkpoint_dir.h"
#include "train/feature_cache.h"

namespace gp::train {

double learning_rate(std::int64_t step, std::int64_t total_steps, double lr, double min_lr,
                     int warmup_steps) {
  if (step < warmup_steps) return lr * static_cast<double>(step + 1) / warmup_steps;
  const double span = std::max<double>(1.0, static_cast<double>(total_steps - warmup_steps));
  const double t = std::min(1.0, static_cast<double>(step - warmup_steps) / span);
  return min_lr + 0.5 * (lr - min_lr) * (1.0 + std::cos(std::numbers::pi * t));
}

torch::Tensor counterfactual_instruction_loss(const torch::Tensor& logits, const torch::Tensor& target) {
  auto p = torch::softmax(logits.flatten(1).to(torch::kFloat32), 1);
  auto k = target / std::get<0>(target.max(1, true)).clamp_min(1e-12);
  auto q = (p * k).sum(1).clamp_max(1.0 - 1e-6);
  return -torch::log1p(-q).mean();
}

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Enables bf16 autocast on CUDA for its lifetime.
class CudaAutocast {
 public:
  explicit CudaAutocast(bool on) : on_(on) {
    if (!on_) return;
    at::autocast::set_autocast_enabled(at::kCUDA, true);
    at::autocast::set_autocast_dtype(at::kCUDA, at::kBFloat16);
  }
  ~CudaAutocast() {
    if (!on_) return;
    at::autocast::set_autocast_enabled(at::kCUDA, false);
    at::autocast::clear_cache();
  }

 private:
  bool on_;
};

struct Batcher {
  const GazeDataSource& source;
  model::FrozenEncoders& encoders;
  FeatureCache& cache;
  bool recompute;
  int num_frames;
  double sigma;
  int grid;  // output grid side (224 for the paper's head)
  torch::Device device;
  std::map<std::string, model::TextTokens> text;  // CPU

  const model::TextTokens& text_for(const std::string& instruction) {
    auto it = text.find(instruction);
    if (it == text.end()) {
      auto t = encoders.encode_text(instruction);
      it = text.emplace(instruction, model::TextTokens{t.tokens.to(torch::kCPU), t.mask.to(torch::kCPU)})
               .first;
    }
    return it->second;
  }

  // vision [B,N,196,Dv], text [B,T,Dt], mask [B,T], target [B,224*224]
  std::tuple<torch::Tensor, torch::Tensor, torch::Tensor, torch::Tensor> make(
      const std::vector<Sample>& batch) {
    std::vector<torch::Tensor> vis;
    std::vector<const model::TextTokens*> txt;
    const std::size_t cells = static_cast<std::size_t>(grid) * grid;
    std::vector<float> targets(batch.size() * cells);
    const double sx = static_cast<double>(grid) / source.width();
    const double sy = static_cast<double>(grid) / source.height();
    for (std::size_t i = 0; i < batch.size(); ++i) {
      const auto& s = batch[i];
      const auto& ep = source.episode(s.episode_index);
      auto frames = window_frames(s.frame, num_frames);
      vis.push_back(recompute ? encode_frames_uncached(encoders, source, s.episode_index, frames)
                              : cache.get(s.episode_index, frames));  // [N,196,Dv]
      txt.push_back(&text_for(ep.instruction));
      const Vec2 g = ep.gaze[static_cast<std::size_t>(s.frame)];
      gaussian_target({g.x * sx, g.y * sy}, sigma, grid, grid,
                      std::span<float>(targets.data() + i * cells, cells));
    }
    auto [tokens, mask] = pad_text(txt);
    const auto b = static_cast<std::int64_t>(batch.size());
    auto target =
        torch::from_blob(targets.data(), {b, static_cast<std::int64_t>(cells)}, torch::kFloat32).clone();
    return {torch::stack(vis, 0).to(device), tokens.to(device), mask.to(device), target.to(device)};
  }

  // Text tokens [B,T,Dt] and mask [B,T] of `instructions`, padded to the longest.
  std::pair<torch::Tensor, torch::Tensor> text_batch(const std::vector<std::string>& instructions) {
    std::vector<const model::TextTokens*> txt;
    for (const auto& s : instructions) txt.push_back(&text_for(s));
    auto [tokens, mask] = pad_text(txt);
    return {tokens.to(device), mask.to(device)};
  }

  std::pair<torch::Tensor, torch::Tensor> pad_text(const std::vector<const model::TextTokens*>& txt) const {
    return model::pad_text_tokens(txt, encoders.text_width());
  }
};

torch::Tensor loss_of(const torch::Tensor& logits, const torch::Tensor& target) {
  auto logp = torch::log_softmax(logits.flatten(1).to(torch::kFloat32), 1);  // [B,224*224]
  return -(target * logp).sum(1).mean();
}

struct State {
  int epochs_done = 0;
  std::int64_t step = 0;
  double best_val = std::numeric_limits<double>::infinity();
  int best_epoch = -1;
  int bad_epochs = 0;
};

void save_checkpoint(const std::filesystem::path& out, model::GazePredictor& head, torch::optim::AdamW& opt,
                     const State& st) {
  nlohmann::json j = {{"epochs_done", st.epochs_done}, {"step", st.step},
                      {"best_val_loss", st.best_val},  {"best_epoch", st.best_epoch},
                      {"bad_epochs", st.bad_epochs},   {"commit", git_commit()}};
  save_checkpoint_dir(out, *head, opt, j, "head.pt", "predictor weights");
}

State load_checkpoint(const std::filesystem::path& out, model::GazePredictor& head,
                      torch::optim::AdamW& opt) {
  const auto j = load_checkpoint_dir(out, *head, opt, "head.pt", "predictor weights");
  State st;
  st.epochs_done = j.at("epochs_done").get<int>();
  st.step = j.at("step").get<std::int64_t>();
  st.best_val = j.at("best_val_loss").is_number() ? j.at("best_val_loss").get<double>()
                                                  : std::numeric_limits<double>::infinity();
  st.best_epoch = j.at("best_epoch").get<int>();
  st.bad_epochs = j.at("bad_epochs").get<int>();
  return st;
}

}  // namespace

TrainResult train_predictor(const GazeDataSource& source, model::FrozenEncoders& encoders,
                            const TrainOptions& o) {
  const auto t_start = Clock::now();
  TrainResult result;
  std::filesystem::create_directories(o.out);
  const auto run_json = o.out / "run.json";

  // --- data: split, sampled timesteps (all recorded) ---
  Split split;
  if (o.resume && std::filesystem::exists(run_json)) {
    split = Split::from_json(read_json_file(run_json).at("split"));
  } else {
    split = split_episodes(source.episodes(), o.val_fraction, o.seed, o.test_fraction);
  }
  if (split.train.empty() || split.val.empty())
    throw UserError("dataset " + o.dataset +
                    ": need at least 2 episodes of some task for a train/validation split, got " +
                    std::to_string(source.episodes().size()) + " episodes");
  result.split = split;
  const auto train_samples = sample_timesteps(source.episodes(), split.train, o.seed);
  const auto val_samples = sample_timesteps(source.episodes(), split.val, o.seed + 1);
  std::vector<std::string> tasks;
  for (const auto& s : train_samples) tasks.push_back(source.episode(s.episode_index).task);
  TaskBalancedSampler sampler(train_samples, tasks, o.seed);
  // For the counterfactual-instruction term: (task, instruction) -> the task's other
  // instructions in the training split (sorted); only tasks with several instructions appear.
  std::map<std::pair<std::string, std::string>, std::vector<std::string>> other_instructions;
  if (o.instruction_contrast > 0.0) {
    std::map<std::string, std::set<std::string>> seen;
    for (auto e : split.train) seen[source.episode(e).task].insert(source.episode(e).instruction);
    for (const auto& [task, set] : seen)
      for (const auto& own : set)
        for (const auto& other : set)
          if (other != own) other_instructions[{task, own}].push_back(other);
  }

  auto cfg = o.predictor;
  cfg.vision_width = static_cast<int>(encoders.vision_width());
  cfg.text_width = static_cast<int>(encoders.text_width());

  // --- features: fill the cache once for every frame any window reads ---
  const auto device = encoders.device();
  FeatureCache cache(o.cache_dir, encoders, source);
  const auto t_feat = Clock::now();
  if (!o.recompute_features) {
    std::map<std::int64_t, std::set<std::int64_t>> need;
    for (const auto* list : {&train_samples, &val_samples})
      for (const auto& s : *list)
        for (auto f : window_frames(s.frame, cfg.num_frames)) need[s.episode_index].insert(f);
    for (const auto& [ep, frames] : need) cache.ensure(ep, {frames.begin(), frames.end()});
  }
  result.feature_seconds = since(t_feat);

  torch::manual_seed(o.seed);
  model::GazePredictor head(cfg);
  head->to(device);
  torch::optim::AdamW opt(
      head->parameters(),
      torch::optim::AdamWOptions(o.lr).betas(std::make_tuple(0.9, 0.999)).weight_decay(o.weight_decay));
  State st;
  const auto metrics_path = o.out / "metrics.jsonl";
  // A kill between the checkpoint's two renames leaves only checkpoint.old: resume from it.
  if (o.resume && has_checkpoint_dir(o.out)) {
    st = load_checkpoint(o.out, head, opt);
    truncate_metrics(metrics_path, st.epochs_done, st.step);
  } else {
    if (o.resume)
      std::fprintf(stderr, "train: --resume given but no checkpoint in %s: starting fresh\n", o.out.c_str());
    std::filesystem::remove(metrics_path);
    std::filesystem::remove_all(o.out / "checkpoint");
    nlohmann::json run = {{"encoder", o.encoder_json},
                          {"predictor", cfg.to_json()},
                          {"tokenizer", encoders.tokenizer_name()},
                          {"sigma", o.sigma},
                          {"seed", o.seed},
                          {"dataset", o.dataset},
                          {"image_size", {source.width(), source.height()}},
                          {"split", split.to_json()},
                          {"samples", {{"train", train_samples.size()}, {"val", val_samples.size()}}},
                          {"optim",
                           {{"lr", o.lr},
                            {"min_lr", o.min_lr},
                            {"warmup_steps", o.warmup_steps},
                            {"weight_decay", o.weight_decay},
                            {"batch_size", o.batch_size},
                            {"epochs", o.epochs},
                            {"patience", o.patience},
                            {"instruction_contrast", o.instruction_contrast}}},
                          {"commit", git_commit()}};
    write_json_atomic(run_json, run);
  }

  Batcher batcher{source, encoders, cache, o.recompute_features, cfg.num_frames, o.sigma, cfg.output_size(),
                  device, {}};
  const auto n_train = train_samples.size();
  const auto steps_per_epoch = static_cast<std::int64_t>((n_train + o.batch_size - 1) / o.batch_size);
  const auto total_steps = steps_per_epoch * o.epochs;
  const bool autocast = device.is_cuda();
  std::ofstream metrics(metrics_path, std::ios::app);
  ProgressBar bar(o.progress || ::isatty(2));
  int epochs_this_call = 0;

  while (st.epochs_done < o.epochs && st.bad_epochs < o.patience) {
    const int epoch = st.epochs_done;
    const auto t_epoch = Clock::now();
    head->train();
    auto order = sampler.epoch_order(epoch, n_train);
    double loss_sum = 0.0;
    std::int64_t loss_n = 0;
    bar.start("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(o.epochs), steps_per_epoch);
    for (std::int64_t b = 0; b < steps_per_epoch; ++b) {
      std::vector<Sample> batch;
      for (std::size_t i = static_cast<std::size_t>(b) * o.batch_size;
           i < std::min(n_train, (b + 1) * static_cast<std::size_t>(o.batch_size)); ++i)
        batch.push_back(train_samples[order[i]]);
      const auto batch_n = static_cast<std::int64_t>(batch.size());
      auto [vis, txt, msk, target] = batcher.make(batch);
      const double lr = learning_rate(st.step, total_steps, o.lr, o.min_lr, o.warmup_steps);
      for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
      opt.zero_grad();
      torch::Tensor loss, contrast;
      {
        CudaAutocast ac(autocast);
        loss = loss_of(head->forward(vis, txt, msk), target);
        std::vector<std::int64_t> rows;
        std::vector<std::string> others;
        for (std::size_t i = 0; i < batch.size(); ++i) {
          const auto& ep = source.episode(batch[i].episode_index);
          const auto it = other_instructions.find({ep.task, ep.instruction});
          if (it == other_instructions.end()) continue;
          rows.push_back(static_cast<std::int64_t>(i));
          others.push_back(it->second[static_cast<std::size_t>(st.step + static_cast<std::int64_t>(i)) %
                                      it->second.size()]);
        }
        if (!rows.empty()) {
          auto idx = torch::tensor(rows, torch::kLong).to(device);
          auto [ct, cm] = batcher.text_batch(others);
          contrast = counterfactual_instruction_loss(head->forward(vis.index_select(0, idx), ct, cm),
                                                     target.index_select(0, idx));
        }
      }
      const double l = loss.item<double>();
      if (contrast.defined()) loss = loss + o.instruction_contrast * contrast;
      loss.backward();
      opt.step();
      loss_sum += l * static_cast<double>(batch_n);
      loss_n += batch_n;
      nlohmann::json step_row = {
          {"kind", "step"}, {"step", st.step}, {"epoch", epoch}, {"loss", l}, {"lr", lr}};
      if (contrast.defined()) step_row["contrast"] = contrast.item<double>();
      metrics << step_row.dump() << "\n";
      ++st.step;
      ++result.steps;
      bar.update(b + 1, "loss " + std::to_string(l).substr(0, 6));
    }
    // validation
    head->eval();
    double val_sum = 0.0;
    {
      torch::NoGradGuard ng;
      for (std::size_t i = 0; i < val_samples.size(); i += static_cast<std::size_t>(o.batch_size)) {
        std::vector<Sample> batch(val_samples.begin() + static_cast<std::ptrdiff_t>(i),
                                  val_samples.begin() + static_cast<std::ptrdiff_t>(
                                                            std::min(val_samples.size(), i + o.batch_size)));
        auto [vis, txt, msk, target] = batcher.make(batch);
        CudaAutocast ac(autocast);
        val_sum +=
            loss_of(head->forward(vis, txt, msk), target).item<double>() * static_cast<double>(batch.size());
      }
    }
    const double val_loss = val_sum / static_cast<double>(val_samples.size());
    const double train_loss = loss_sum / static_cast<double>(std::max<std::int64_t>(1, loss_n));
    st.epochs_done = epoch + 1;
    if (val_loss < st.best_val) {
      st.best_val = val_loss;
      st.best_epoch = epoch;
      st.bad_epochs = 0;
      model::save_predictor_weights(head, o.out / "model.pt");
    } else {
      ++st.bad_epochs;
    }
    const double secs = since(t_epoch);
    bar.finish("train " + std::to_string(train_loss).substr(0, 6) + " val " +
               std::to_string(val_loss).substr(0, 6));
    metrics << nlohmann::json{{"kind", "epoch"},
                              {"epoch", epoch},
                              {"train_loss", train_loss},
                              {"val_loss", val_loss},
                              {"seconds", secs}}
                   .dump()
            << "\n";
    metrics.flush();
    save_checkpoint(o.out, head, opt, st);
    ++epochs_this_call;
    if (o.stop_after_epochs > 0 && epochs_this_call >= o.stop_after_epochs) break;
  }
  result.epochs_done = st.epochs_done;
  result.best_epoch = st.best_epoch;
  result.best_val_loss = st.best_val;
  result.early_stopped = st.bad_epochs >= o.patience;
  result.frames_computed = cache.frames_computed();
  result.frames_loaded = cache.frames_loaded();
  result.seconds = since(t_start);
  return result;
}

}  // namespace gp::train
