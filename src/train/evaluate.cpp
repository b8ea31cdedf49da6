#include "train/evaluate.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <map>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/heatmap.h"
#include "core/json_file.h"
#include "model/readout.h"
#include "train/sample_images.h"

namespace gp::train {
namespace {

double dist(Vec2 a, Vec2 b) { return std::hypot(a.x - b.x, a.y - b.y); }

// RFC 4180 quoting when the task name needs it.
std::string csv_field(const std::string& v) {
  if (v.find_first_of(",\"\n") == std::string::npos) return v;
  std::string out = "\"";
  for (char c : v) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

EpisodePrediction predict_episode(model::PredictorRun& run, FeatureCache& cache, const GazeDataSource& source,
                                  std::int64_t episode_index, const std::string& instruction,
                                  const std::vector<std::int64_t>& keep_heatmaps, double ema_alpha) {
  torch::NoGradGuard ng;
  const auto& ep = source.episode(episode_index);
  const auto device = run.encoders.device();
  const int n = run.config.num_frames;
  const int s = run.config.output_size();
  std::vector<std::int64_t> all(static_cast<std::size_t>(ep.length));
  for (std::int64_t f = 0; f < ep.length; ++f) all[static_cast<std::size_t>(f)] = f;
  cache.ensure(episode_index, all);
  auto text = run.encoders.encode_text(instruction);
  // Per-frame conditioning once (the streaming runtime's cache), then a window per frame.
  std::vector<torch::Tensor> cond_parts;
  constexpr std::int64_t kChunk = 32;
  for (std::int64_t f0 = 0; f0 < ep.length; f0 += kChunk) {
    std::vector<std::int64_t> fr(all.begin() + f0, all.begin() + std::min(ep.length, f0 + kChunk));
    auto vis = cache.get(episode_index, fr).to(device);  // [c,196,Dv]
    const auto c = vis.size(0);
    cond_parts.push_back(
        run.head->condition_frame(vis, text.tokens.expand({c, -1, -1}), text.mask.expand({c, -1})));
  }
  auto cond = torch::cat(cond_parts, 0);  // [L,196,D]
  std::set<std::int64_t> keep(keep_heatmaps.begin(), keep_heatmaps.end());
  EpisodePrediction out;
  const double target_mass = target_peak_mass_3x3(run.sigma, s, s);
  Ema ema(model::resolve_ema_alpha(ema_alpha, run.run));
  for (std::int64_t f0 = 0; f0 < ep.length; f0 += kChunk) {
    const auto f1 = std::min(ep.length, f0 + kChunk);
    std::vector<torch::Tensor> windows;
    for (std::int64_t t = f0; t < f1; ++t) {
      auto idx = torch::tensor(window_frames(t, n), torch::kInt64).to(device);
      windows.push_back(cond.index_select(0, idx));  // [N,196,D]
    }
    auto logits = run.head->fuse_and_decode(torch::stack(windows, 0));  // [c,224,224]
    const auto probs = model::gaze_probabilities(logits);               // [c,224*224]
    for (std::int64_t i = 0; i < f1 - f0; ++i) {
      std::span<const float> p(probs[i].data_ptr<float>(), static_cast<std::size_t>(s) * s);
      const GazeReading reading = read_gaze(p, s, s, source.width(), source.height(), target_mass);
      out.raw.push_back(reading.point);
      out.ema.push_back(ema.update(reading.point));
      out.confidence.push_back(reading.confidence);
      if (keep.count(f0 + i)) out.heatmaps.emplace_back(p.begin(), p.end());
    }
  }
  return out;
}

nlohmann::json evaluate_predictor(model::PredictorRun& run, const GazeDataSource& source,
                                  const EvalOptions& o) {
  const auto split = Split::from_json(run.run.at("split"));
  if (o.split != "val" && o.split != "test")
    throw UserError("eval split: expected val or test, got '" + o.split + "'");
  const auto& episodes = split.named(o.split);
  if (episodes.empty())
    throw UserError((run.dir / "run.json").string() + ": the split has no " + o.split +
                    " episodes (train with --test-fraction > 0 for a test split)");
  const double alpha = model::resolve_ema_alpha(o.ema_alpha, run.run);
  FeatureCache cache(o.cache_dir, run.encoders, source);
  // Training-set mean gaze (stored pixels).
  Vec2 mean{0, 0};
  double count = 0;
  for (auto e : split.train)
    for (const auto& g : source.episode(e).gaze) {
      mean.x += g.x;
      mean.y += g.y;
      count += 1;
    }
  if (count > 0) mean = {mean.x / count, mean.y / count};
  const Vec2 center{source.width() / 2.0, source.height() / 2.0};
  const double to2160 = 2160.0 / source.width();
  const double to224 = 224.0 / source.width();

  struct Acc {
    std::int64_t n = 0;
    double ema = 0, raw = 0, center = 0, mean = 0;
  };
  std::map<std::string, Acc> acc;
  // Error against confidence over every evaluated frame: bins of width 0.1 on [0, 1].
  constexpr int kBins = 10;
  std::vector<Acc> by_conf(kBins);
  std::ostringstream csv;
  csv << "episode,task,frame,gaze_x,gaze_y,pred_x,pred_y,raw_x,raw_y,err_px,confidence\n";
  nlohmann::json samples = nlohmann::json::array();
  std::set<std::string> sampled_tasks;
  const auto sample_dir = run.dir / "eval_samples";
  if (o.write_samples) std::filesystem::create_directories(sample_dir);
  for (auto e : episodes) {
    const auto& ep = source.episode(e);
    std::vector<std::int64_t> keep;
    const bool take = o.write_samples && !sampled_tasks.count(ep.task);
    if (take) {
      const auto start = std::max<std::int64_t>(0, ep.length / 2 - o.sample_strip / 2);
      for (std::int64_t f = start; f < std::min(ep.length, start + o.sample_strip); ++f) keep.push_back(f);
    }
    auto pred = predict_episode(run, cache, source, e, ep.instruction, keep, alpha);
    auto& a = acc[ep.task];
    for (std::int64_t f = 0; f < ep.length; ++f) {
      const auto& g = ep.gaze[static_cast<std::size_t>(f)];
      a.ema += dist(pred.ema[static_cast<std::size_t>(f)], g);
      a.raw += dist(pred.raw[static_cast<std::size_t>(f)], g);
      a.center += dist(center, g);
      a.mean += dist(mean, g);
      ++a.n;
      const double conf = pred.confidence[static_cast<std::size_t>(f)];
      Acc& b = by_conf[static_cast<std::size_t>(std::clamp(static_cast<int>(conf * kBins), 0, kBins - 1))];
      b.ema += dist(pred.ema[static_cast<std::size_t>(f)], g);
      b.raw += dist(pred.raw[static_cast<std::size_t>(f)], g);
      ++b.n;
      if (!o.per_frame_csv.empty()) {
        const auto& p = pred.ema[static_cast<std::size_t>(f)];
        const auto& r = pred.raw[static_cast<std::size_t>(f)];
        char row[256];
        std::snprintf(row, sizeof row, ",%lld,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.6f\n",
                      static_cast<long long>(f), g.x, g.y, p.x, p.y, r.x, r.y, dist(p, g), conf);
        csv << e << ',' << csv_field(ep.task) << row;
      }
    }
    if (take) {
      sampled_tasks.insert(ep.task);
      auto frames = source.read_frames(e, keep);
      for (std::size_t i = 0; i < keep.size(); ++i) {
        const auto f = keep[i];
        std::string safe_task;
        for (char c : ep.task) safe_task += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
        const std::string stem =
            safe_task.substr(0, 24) + "_ep" + std::to_string(e) + "_f" + std::to_string(f);
        write_sample_png(sample_dir / (stem + ".png"), frames[i]);
        write_heatmap_png(sample_dir / (stem + "_heat.png"), pred.heatmaps[i], run.config.output_size());
        const auto& g = ep.gaze[static_cast<std::size_t>(f)];
        const auto& p = pred.ema[static_cast<std::size_t>(f)];
        samples.push_back({{"task", ep.task},
                           {"episode", e},
                           {"frame_index", f},
                           {"image", "eval_samples/" + stem + ".png"},
                           {"heatmap", "eval_samples/" + stem + "_heat.png"},
                           {"gaze_true", {g.x, g.y}},
                           {"gaze_pred", {p.x, p.y}}});
      }
    }
  }
  nlohmann::json tasks = nlohmann::json::object();
  Acc total;
  double sum_ema = 0, sum_raw = 0, sum_c = 0, sum_m = 0;
  for (const auto& [task, a] : acc) {
    const double n = static_cast<double>(std::max<std::int64_t>(1, a.n));
    tasks[task] = {{"n_frames", a.n},
                   {"l2_2160", a.ema / n * to2160},
                   {"l2_224", a.ema / n * to224},
                   {"l2_2160_raw", a.raw / n * to2160},
                   {"l2_224_raw", a.raw / n * to224},
                   {"baseline_center_l2_2160", a.center / n * to2160},
                   {"baseline_mean_l2_2160", a.mean / n * to2160}};
    total.n += a.n;
    sum_ema += a.ema / n;
    sum_raw += a.raw / n;
    sum_c += a.center / n;
    sum_m += a.mean / n;
  }
  const double k = static_cast<double>(std::max<std::size_t>(1, acc.size()));
  nlohmann::json bins = nlohmann::json::array();
  for (int i = 0; i < kBins; ++i) {
    const Acc& b = by_conf[static_cast<std::size_t>(i)];
    const double n = static_cast<double>(b.n);
    bins.push_back({{"lo", i / static_cast<double>(kBins)},
                    {"hi", (i + 1) / static_cast<double>(kBins)},
                    {"n_frames", b.n},
                    {"l2_2160", b.n ? nlohmann::json(b.ema / n * to2160) : nlohmann::json(nullptr)},
                    {"l2_2160_raw", b.n ? nlohmann::json(b.raw / n * to2160) : nlohmann::json(nullptr)}});
  }
  nlohmann::json result = {{"tasks", tasks},
                           {"mean",
                            {{"n_frames", total.n},
                             {"l2_2160", sum_ema / k * to2160},
                             {"l2_224", sum_ema / k * to224},
                             {"l2_2160_raw", sum_raw / k * to2160},
                             {"l2_224_raw", sum_raw / k * to224},
                             {"baseline_center_l2_2160", sum_c / k * to2160},
                             {"baseline_mean_l2_2160", sum_m / k * to2160}}},
                           {"confidence_bins", bins},
                           {"episodes", episodes},
                           {"split", o.split},
                           {"ema_alpha", alpha},
                           {"run", run.dir.string()},
                           {"dataset", o.dataset},
                           {"image_size", {source.width(), source.height()}}};
  write_json_atomic(o.out_json.empty() ? run.dir / "eval.json" : o.out_json, result);
  if (!o.per_frame_csv.empty()) write_text_atomic(o.per_frame_csv, csv.str());
  if (o.write_samples) write_json_atomic(run.dir / "eval_samples.json", samples);
  return result;
}

nlohmann::json select_readout(model::PredictorRun& run, const GazeDataSource& source,
                              const std::filesystem::path& cache_dir) {
  const auto split = Split::from_json(run.run.at("split"));
  if (split.val.empty())
    throw UserError((run.dir / "run.json").string() + ": no validation episodes to select on");
  FeatureCache cache(cache_dir, run.encoders, source);
  constexpr std::size_t kGrid = std::size(kReadoutAlphaGrid);
  // per task: summed error per grid alpha, frames
  std::map<std::string, std::pair<std::array<double, kGrid>, std::int64_t>> acc;
  std::int64_t frames = 0;
  for (auto e : split.val) {
    const auto& ep = source.episode(e);
    const auto pred = predict_episode(run, cache, source, e, ep.instruction, {}, 1.0);
    auto& [sums, n] = acc[ep.task];
    for (std::size_t k = 0; k < kGrid; ++k) {
      Ema ema(kReadoutAlphaGrid[k]);
      for (std::int64_t f = 0; f < ep.length; ++f)
        sums[k] +=
            dist(ema.update(pred.raw[static_cast<std::size_t>(f)]), ep.gaze[static_cast<std::size_t>(f)]);
    }
    n += ep.length;
    frames += ep.length;
  }
  const double to2160 = 2160.0 / source.width();
  std::array<double, kGrid> mean{};
  for (const auto& [task, a] : acc)
    for (std::size_t k = 0; k < kGrid; ++k)
      mean[k] += a.first[k] / static_cast<double>(std::max<std::int64_t>(1, a.second)) * to2160 /
                 static_cast<double>(acc.size());
  const auto best = static_cast<std::size_t>(std::min_element(mean.begin(), mean.end()) - mean.begin());
  nlohmann::json readout = {
      {"ema_alpha", kReadoutAlphaGrid[best]},
      {"selected_on", "val"},
      {"grid", std::vector<double>(std::begin(kReadoutAlphaGrid), std::end(kReadoutAlphaGrid))},
      {"val_l2_2160", std::vector<double>(mean.begin(), mean.end())},
      {"val_frames", frames}};
  auto on_disk = read_json_file(run.dir / "run.json");
  on_disk["readout"] = readout;
  write_json_atomic(run.dir / "run.json", on_disk);
  run.run["readout"] = readout;
  return readout;
}

}  // namespace gp::train
