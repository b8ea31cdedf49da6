#include "policy/policy_train.h"

#include <chrono>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <random>

#include "core/error.h"
#include "core/json_file.h"
#include "core/progress.h"
#include "core/version.h"
#include "model/text_batch.h"
#include "policy/policy_data.h"
#include "train/checkpoint_dir.h"
#include "train/data.h"
#include "train/encoder_choice.h"
#include "train/trainer.h"

namespace gp::policy {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

torch::Tensor vec_tensor(const std::vector<float>& v) { return torch::tensor(v, torch::kFloat32); }

// Text tokens of every instruction, padded to the longest: [I,T,Dt] and mask [I,T].
std::pair<torch::Tensor, torch::Tensor> text_bank(model::FrozenEncoders& enc,
                                                  const std::vector<std::string>& instr) {
  std::vector<model::TextTokens> t;
  for (const auto& s : instr) t.push_back(enc.encode_text(s));
  std::vector<const model::TextTokens*> ptrs;
  for (const auto& x : t) ptrs.push_back(&x);
  return model::pad_text_tokens(ptrs, enc.text_width());
}

// Each sample of x [B,C,H,W] shifted by its own (dx, dy) in [-pad, pad], edges repeated: the
// crop of a replicate-padded image. Offsets come from (seed, step), so a resumed run draws the
// same ones.
torch::Tensor random_shift(const torch::Tensor& x, int pad, std::uint64_t seed, std::int64_t step) {
  if (pad <= 0) return x;
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(step) + 1);
  std::uniform_int_distribution<int> offset(-pad, pad);
  const auto h = x.size(2), w = x.size(3);
  const auto rows = torch::arange(h, torch::kInt64), cols = torch::arange(w, torch::kInt64);
  std::vector<torch::Tensor> out;
  out.reserve(static_cast<std::size_t>(x.size(0)));
  for (std::int64_t b = 0; b < x.size(0); ++b) {
    const int dx = offset(rng), dy = offset(rng);
    out.push_back(
        x[b].index_select(1, (rows + dy).clamp(0, h - 1)).index_select(2, (cols + dx).clamp(0, w - 1)));
  }
  return torch::stack(out);
}

struct Batch {
  torch::Tensor head, left, right, state, text, mask, target, gaze;
};

}  // namespace

PolicyTrainResult train_policy(const PolicyTrainOptions& o) {
  const auto t_start = Clock::now();
  PolicyTrainResult result;
  auto log = [&](const std::string& s) {
    if (o.log) o.log(s);
  };
  if (o.epochs < 1) throw UserError("--epochs must be >= 1, got " + std::to_string(o.epochs));
  if (o.batch_size < 1) throw UserError("--batch-size must be >= 1, got " + std::to_string(o.batch_size));
  if (!(o.aux_gaze_weight >= 0.0)) throw UserError("--aux-gaze-weight must be >= 0");
  if (o.threads > 0) torch::set_num_threads(o.threads);
  std::filesystem::create_directories(o.out);
  const auto run_json = o.out / "run.json";

  // --- data ---
  PolicyConfig cfg = o.config;
  LoadOptions lo;
  lo.tasks = o.tasks;
  lo.gaze_grid = o.aux_gaze_weight > 0.0 ? cfg.grid() : 0;
  lo.frame_stride = o.frame_stride;
  ProgressBar load_bar(o.progress);
  load_bar.start("decode", 0);
  lo.progress = [&](std::int64_t done, std::int64_t total) {
    if (done == 1) load_bar.start("decode", total);
    load_bar.update(done);
  };
  const auto t_load = Clock::now();
  std::vector<std::filesystem::path> roots{o.dataset};
  roots.insert(roots.end(), o.extra_datasets.begin(), o.extra_datasets.end());
  const PolicyData data = load_policy_data(roots, lo);
  load_bar.finish();
  result.load_seconds = since(t_load);
  cfg.head_size = static_cast<int>(data.head.size(3));
  if (data.head.size(2) != data.head.size(3))
    throw UserError(o.dataset.string() + ": the head camera must be square, got " +
                    std::to_string(data.head.size(3)) + "x" + std::to_string(data.head.size(2)));
  cfg.wrist_width = static_cast<int>(data.left.size(3));
  cfg.wrist_height = static_cast<int>(data.left.size(2));
  log("policy-train: " + std::to_string(data.episodes.size()) + " episodes, " +
      std::to_string(data.frames()) + " frames (" + std::to_string(data.head.size(0)) +
      " with images, frame stride " + std::to_string(data.frame_stride) + ") decoded in " +
      std::to_string(static_cast<int>(result.load_seconds)) + " s");

  std::vector<train::GazeEpisode> ge;
  std::map<std::int64_t, std::int64_t> position_of;
  for (std::size_t i = 0; i < data.episodes.size(); ++i) {
    train::GazeEpisode g;
    // With several datasets, an episode's id in the split is (dataset << 32) + its index there.
    g.episode_index =
        (static_cast<std::int64_t>(data.episodes[i].source) << 32) + data.episodes[i].episode_index;
    g.task = data.episodes[i].task;
    g.length = data.episodes[i].length;
    ge.push_back(g);
    position_of[g.episode_index] = static_cast<std::int64_t>(i);
  }
  // The run being resumed, read once: its split, stride and normalisation are kept.
  std::optional<nlohmann::json> prev;
  if (o.resume && std::filesystem::exists(run_json)) prev = gp::read_json_file(run_json);
  train::Split split;
  if (prev) {
    const int prev_stride = prev->value("train", nlohmann::json::object()).value("frame_stride", 1);
    if (prev_stride != o.frame_stride)
      throw UserError(run_json.string() + ": the run was trained with frame stride " +
                      std::to_string(prev_stride) + "; --resume with --frame-stride " +
                      std::to_string(o.frame_stride) + " would change it");
    split = train::Split::from_json(prev->at("split"));
  } else
    split = train::split_episodes(ge, o.val_fraction, o.seed);
  if (split.train.empty() || split.val.empty())
    throw UserError(o.dataset.string() +
                    ": need at least 2 episodes of some task for a train/validation split");
  std::vector<std::int64_t> train_pos, val_pos;
  for (auto e : split.train) train_pos.push_back(position_of.at(e));
  for (auto e : split.val) val_pos.push_back(position_of.at(e));

  // --- encoders, text, normalisation ---
  train::EncoderChoice choice;
  choice.clip_dir = o.clip_dir;
  std::unique_ptr<model::FrozenEncoders> encoders;
  const auto encoder_json = train::prepare_encoders(choice, o.out, torch::kCPU, encoders);
  cfg.text_width = static_cast<int>(encoders->text_width());
  cfg = PolicyConfig::from_json(cfg.to_json());  // validates the sizes
  const auto [bank_tokens, bank_mask] = text_bank(*encoders, data.instructions);
  const auto chunk_rows = policy::chunk_rows(data, cfg.horizon);  // [N,H]
  NormStats norm;
  if (prev)
    norm = NormStats::from_json(prev->at("norm"), run_json.string());
  else
    norm = compute_norm_stats(data, train_pos, delta_mask(cfg), chunk_rows);
  const auto s_mean = vec_tensor(norm.state_mean), s_std = vec_tensor(norm.state_std);
  const auto a_mean = vec_tensor(norm.action_mean), a_std = vec_tensor(norm.action_std);
  const auto state_n = (data.state - s_mean) / s_std;  // [N,14]
  const auto dmask = delta_mask(cfg);                  // [14]
  const auto instr_of =
      torch::tensor(std::vector<std::int64_t>(data.frame_instruction.begin(), data.frame_instruction.end()));

  std::vector<train::Sample> samples;
  std::vector<std::string> sample_tasks;
  std::vector<std::int64_t> sample_row;
  for (auto p : train_pos) {
    const auto& e = data.episodes[static_cast<std::size_t>(p)];
    for (std::int64_t t = 0; t < e.length; t += data.frame_stride) {
      samples.push_back({p, t});
      sample_tasks.push_back(e.task);
      sample_row.push_back(e.first + t);
    }
  }
  std::vector<std::int64_t> val_rows;
  for (auto p : val_pos) {
    const auto& e = data.episodes[static_cast<std::size_t>(p)];
    for (std::int64_t t = 0; t < e.length; t += data.frame_stride) val_rows.push_back(e.first + t);
  }
  train::TaskBalancedSampler sampler(samples, sample_tasks, o.seed);

  auto make_batch = [&](const std::vector<std::int64_t>& rows) {
    const auto idx = torch::tensor(rows, torch::kInt64);
    Batch b;
    const auto img = data.image_row.index_select(0, idx);
    b.head = data.head.index_select(0, img);
    b.left = data.left.index_select(0, img);
    b.right = data.right.index_select(0, img);
    b.state = state_n.index_select(0, idx);
    const auto ins = instr_of.index_select(0, idx);
    b.text = bank_tokens.index_select(0, ins);
    b.mask = bank_mask.index_select(0, ins);
    const auto raw = data.action.index_select(0, chunk_rows.index_select(0, idx).flatten())
                         .view({static_cast<std::int64_t>(rows.size()), cfg.horizon, 14});  // [B,H,14]
    b.target = (raw - (dmask * data.state.index_select(0, idx)).unsqueeze(1) - a_mean) / a_std;
    if (data.gaze_target.defined()) b.gaze = data.gaze_target.index_select(0, idx);
    return b;
  };

  // --- model, optimiser, resume ---
  torch::manual_seed(o.seed);
  VisuomotorPolicy model(cfg);
  result.parameters = model->parameter_count();
  torch::optim::AdamW opt(model->parameters(),
                          torch::optim::AdamWOptions(o.lr).betas({0.9, 0.999}).weight_decay(o.weight_decay));
  int epochs_done = 0, best_epoch = -1;
  std::int64_t step = 0;
  double best_val = std::numeric_limits<double>::infinity();
  const auto metrics_path = o.out / "metrics.jsonl";
  nlohmann::json run = {{"kind", "gazeprompt-policy"},
                        {"config", cfg.to_json()},
                        {"norm", norm.to_json()},
                        {"encoder", encoder_json},
                        {"tokenizer", encoders->tokenizer_name()},
                        {"dataset", std::filesystem::absolute(o.dataset).string()},
                        {"datasets",
                         [&] {
                           auto a = nlohmann::json::array();
                           for (const auto& r : roots) a.push_back(std::filesystem::absolute(r).string());
                           return a;
                         }()},
                        {"tasks", o.tasks},
                        {"instructions", data.instructions},
                        {"aux_gaze_weight", o.aux_gaze_weight},
                        {"seed", o.seed},
                        {"commit", git_commit()},
                        {"split", split.to_json()},
                        {"parameters", result.parameters},
                        {"train",
                         {{"epochs", o.epochs},
                          {"batch_size", o.batch_size},
                          {"lr", o.lr},
                          {"min_lr", o.min_lr},
                          {"warmup_steps", o.warmup_steps},
                          {"weight_decay", o.weight_decay},
                          {"val_fraction", o.val_fraction},
                          {"augment_shift", o.augment_shift},
                          {"frame_stride", o.frame_stride}}}};
  if (o.resume && train::has_checkpoint_dir(o.out)) {
    const auto st = train::load_checkpoint_dir(o.out, *model, opt, "model.pt", "policy weights");
    epochs_done = st.at("epochs_done").get<int>();
    step = st.at("step").get<std::int64_t>();
    best_epoch = st.at("best_epoch").get<int>();
    best_val = st.at("best_val_l1").is_number() ? st.at("best_val_l1").get<double>() : best_val;
    train::truncate_metrics(metrics_path, epochs_done, step);
    log("policy-train: resuming after epoch " + std::to_string(epochs_done));
  } else {
    std::filesystem::remove(metrics_path);
    std::filesystem::remove_all(o.out / "checkpoint");
    std::filesystem::remove(o.out / "model.pt");
    gp::write_json_atomic(run_json, run);
  }

  const std::int64_t per_epoch = static_cast<std::int64_t>(samples.size());
  const std::int64_t steps_per_epoch = (per_epoch + o.batch_size - 1) / o.batch_size;
  const std::int64_t total_steps = steps_per_epoch * o.epochs;
  std::FILE* metrics = std::fopen(metrics_path.c_str(), "a");
  if (metrics == nullptr) throw UserError(metrics_path.string() + ": cannot open for writing");
  ProgressBar bar(o.progress);
  double step_seconds = 0.0;
  std::int64_t steps_now = 0;
  int epochs_now = 0;
  for (int epoch = epochs_done; epoch < o.epochs; ++epoch) {
    if (o.stop_after_epochs > 0 && epochs_now >= o.stop_after_epochs) break;
    const auto t_epoch = Clock::now();
    model->train();
    const auto order = sampler.epoch_order(epoch, static_cast<std::size_t>(per_epoch));
    bar.start("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(o.epochs), steps_per_epoch);
    double l1_sum = 0.0;
    std::int64_t l1_n = 0;
    for (std::int64_t s = 0; s < steps_per_epoch; ++s) {
      const auto t_step = Clock::now();
      std::vector<std::int64_t> rows;
      for (std::int64_t i = s * o.batch_size; i < std::min<std::int64_t>(per_epoch, (s + 1) * o.batch_size);
           ++i)
        rows.push_back(sample_row[order[static_cast<std::size_t>(i)]]);
      Batch b = make_batch(rows);
      if (o.augment_shift > 0) {
        b.head = random_shift(b.head, o.augment_shift, o.seed * 3 + 0, step);
        b.left = random_shift(b.left, o.augment_shift, o.seed * 3 + 1, step);
        b.right = random_shift(b.right, o.augment_shift, o.seed * 3 + 2, step);
      }
      const double lr = train::learning_rate(step, total_steps, o.lr, o.min_lr, o.warmup_steps);
      for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
      auto out = model->forward(b.head, b.left, b.right, b.state, b.text, b.mask);
      auto l1 = chunk_l1_loss(out.actions, b.target);
      auto loss = l1;
      torch::Tensor kl;
      if (o.aux_gaze_weight > 0.0) {
        kl = attention_kl_loss(out.attention, b.gaze);
        loss = loss + o.aux_gaze_weight * kl;
      }
      opt.zero_grad();
      loss.backward();
      opt.step();
      const double l1v = l1.item<double>();
      l1_sum += l1v * static_cast<double>(rows.size());
      l1_n += static_cast<std::int64_t>(rows.size());
      nlohmann::json m = {{"kind", "step"}, {"step", step}, {"epoch", epoch}, {"loss", loss.item<double>()},
                          {"l1", l1v},      {"lr", lr}};
      if (kl.defined()) m["kl"] = kl.item<double>();
      std::fprintf(metrics, "%s\n", m.dump().c_str());
      ++step;
      ++steps_now;
      step_seconds += since(t_step);
      char note[64];
      std::snprintf(note, sizeof note, "l1 %.4f", l1v);
      bar.update(s + 1, note);
    }
    // validation
    model->eval();
    double val_sum = 0.0;
    {
      torch::NoGradGuard ng;
      for (std::size_t i = 0; i < val_rows.size(); i += 256) {
        std::vector<std::int64_t> rows(
            val_rows.begin() + static_cast<std::ptrdiff_t>(i),
            val_rows.begin() + static_cast<std::ptrdiff_t>(std::min(val_rows.size(), i + 256)));
        const Batch b = make_batch(rows);
        auto out = model->forward(b.head, b.left, b.right, b.state, b.text, b.mask);
        val_sum += chunk_l1_loss(out.actions, b.target).item<double>() * static_cast<double>(rows.size());
      }
    }
    const double val_l1 = val_sum / static_cast<double>(val_rows.size());
    const double train_l1 = l1_sum / static_cast<double>(std::max<std::int64_t>(1, l1_n));
    char note[96];
    std::snprintf(note, sizeof note, "train l1 %.4f  val l1 %.4f", train_l1, val_l1);
    bar.finish(note);
    if (val_l1 < best_val) {
      best_val = val_l1;
      best_epoch = epoch;
      save_policy_weights(model, o.out / "model.pt");
    }
    ++epochs_done;
    ++epochs_now;
    const double secs = since(t_epoch);
    std::fprintf(metrics, "%s\n",
                 nlohmann::json({{"kind", "epoch"},
                                 {"epoch", epoch},
                                 {"train_l1", train_l1},
                                 {"val_l1", val_l1},
                                 {"seconds", secs}})
                     .dump()
                     .c_str());
    std::fflush(metrics);
    train::save_checkpoint_dir(o.out, *model, opt,
                               {{"epochs_done", epochs_done},
                                {"step", step},
                                {"best_epoch", best_epoch},
                                {"best_val_l1", best_val},
                                {"commit", git_commit()}},
                               "model.pt", "policy weights");
    char line[160];
    std::snprintf(line, sizeof line, "policy-train: epoch %d/%d train l1 %.4f val l1 %.4f (%.0f s)",
                  epoch + 1, o.epochs, train_l1, val_l1, secs);
    log(line);
  }
  std::fclose(metrics);
  result.epochs_done = epochs_done;
  result.best_epoch = best_epoch;
  result.best_val_l1 = best_val;
  result.steps = step;
  result.seconds = since(t_start);
  result.step_ms = steps_now > 0 ? 1000.0 * step_seconds / static_cast<double>(steps_now) : 0.0;
  if (epochs_done >= o.epochs) {
    run["done"] = {
        {"epochs", epochs_done}, {"best_epoch", best_epoch}, {"best_val_l1", best_val}, {"steps", step}};
    gp::write_json_atomic(run_json, run);
  }
  return result;
}

}  // namespace gp::policy
