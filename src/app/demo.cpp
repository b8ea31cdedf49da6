#include "app/demo.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>

#include "analysis/anticipation_dataset.h"
#include "analysis/report.h"
#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "model/device.h"
#include "runtime/streaming_predictor.h"
#include "sim/suite.h"
#include "train/encoder_choice.h"
#include "train/evaluate.h"
#include "train/trainer.h"

namespace gp::app {

using namespace train;
namespace {

std::string swap_colour(const std::string& instruction) {
  auto s = instruction;
  const auto r = s.find("red"), y = s.find("yellow");
  if (r != std::string::npos) return s.replace(r, 3, "yellow");
  if (y != std::string::npos) return s.replace(y, 6, "red");
  return s;
}

}  // namespace

void apply_demo_training(TrainOptions& to, const DemoOptions& o) {
  to.predictor = demo_predictor_config(o.head_width);
  to.epochs = o.epochs;
  to.patience = o.patience;
  to.lr = o.lr;
  to.warmup_steps = o.warmup_steps;
  to.batch_size = o.batch_size;
  to.instruction_contrast = o.instruction_contrast;
}

model::PredictorConfig demo_predictor_config(int width) {
  if (width < 32 || width % 32 != 0)
    throw UserError("demo head width must be a positive multiple of 32, got " + std::to_string(width));
  model::PredictorConfig c;
  c.fusion_dim = width;
  c.cond_ffn = 2 * width;
  c.fusion_ffn = 2 * width;
  c.upsampler_channels = {width / 2, width / 4, width / 4, width / 8};
  return c;
}

SwapResult t1_swap_rate(const std::filesystem::path& run_dir, const std::filesystem::path& dataset,
                        const std::filesystem::path& cache_dir, const std::string& split_name) {
  SwapResult result;
  auto source = open_lerobot_gaze(dataset);
  auto run = model::load_predictor_run(run_dir, model::default_device());
  FeatureCache cache(cache_dir, run.encoders, *source);
  const auto split = Split::from_json(run.run.at("split"));
  std::int64_t hits = 0, frames = 0;
  for (auto e : split.named(split_name)) {
    std::string trace;
    const auto& ep = source->episode(e);
    if (ep.task != "t1") continue;
    const auto& truth = ep.truth;
    if (!truth.contains("placements_px") || !truth.contains("events"))
      throw UserError(dataset.string() + ": sim_truth for episode " + std::to_string(e) +
                      " lacks placements_px/events (needed for the swap check)");
    std::int64_t first_grasp = ep.length;
    for (const auto& ev : truth["events"])
      if (ev.value("type", "") == "grasp" && ev.contains("frame"))
        first_grasp = std::min<std::int64_t>(first_grasp, ev["frame"].get<std::int64_t>());
    struct Bowl {
      Vec2 p;
      bool red;
    };
    std::vector<Bowl> bowls;
    for (const auto& [name, p] : truth["placements_px"].items()) {
      if (name.find("bowl") == std::string::npos || !p.is_array() || p.size() < 2) continue;
      bowls.push_back({{p[0].get<double>(), p[1].get<double>()}, name.rfind("red", 0) == 0});
    }
    if (bowls.empty()) continue;
    const auto swapped = swap_colour(ep.instruction);
    const bool want_red = swapped.find("red") != std::string::npos;
    auto pred = predict_episode(run, cache, *source, e, swapped);
    for (std::int64_t f = 0; f < first_grasp; ++f) {
      const auto g = pred.ema[static_cast<std::size_t>(f)];
      double best = std::numeric_limits<double>::infinity();
      bool red = false;
      for (const auto& b : bowls) {
        const double d = std::hypot(b.p.x - g.x, b.p.y - g.y);
        if (d < best) {
          best = d;
          red = b.red;
        }
      }
      hits += red == want_red;
      trace += red == want_red ? '1' : '0';
      ++frames;
    }
    result.episodes.push_back({{"episode", e}, {"instruction", swapped}, {"hits", trace}});
  }
  result.rate = frames ? static_cast<double>(hits) / static_cast<double>(frames) : 0.0;
  result.frames = frames;
  return result;
}

// The fast path's accuracy on the trained predictor: the first `per_task` validation episodes of
// every task streamed frame by frame through a float32 and a bf16 StreamingPredictor on the
// same run; the raw soft-argmax compared on the 224 grid.
PrecisionAgreement compare_precisions(const std::filesystem::path& run_dir, const GazeDataSource& source,
                                      int per_task, const std::string& split_name) {
  PrecisionAgreement out;
  if (model::inference_dtype(torch::kCPU) != torch::kBFloat16) return out;
  auto run = std::make_shared<model::PredictorRun>(model::load_predictor_run(run_dir, torch::kCPU));
  runtime::StreamingOptions fp32, bf16;
  fp32.bf16 = false;
  runtime::StreamingPredictor full(run, fp32), half(run, bf16);
  out.kernels = half.kernels();
  const auto split = Split::from_json(run->run.at("split"));
  std::map<std::string, int> taken;
  const int grid = run->config.output_size();
  for (auto e : split.named(split_name)) {
    const auto& ep = source.episode(e);
    if (taken[ep.task]++ >= per_task) continue;
    std::vector<std::int64_t> frames(static_cast<std::size_t>(ep.length));
    for (std::int64_t f = 0; f < ep.length; ++f) frames[static_cast<std::size_t>(f)] = f;
    const auto images = source.read_frames(e, frames);
    for (auto* s : {&full, &half}) {
      s->reset();
      s->set_instruction(ep.instruction);
    }
    for (const auto& image : images) {
      const auto a = full.step(image.view()), b = half.step(image.view());
      const double px =
          std::hypot((a.raw.x - b.raw.x) * grid / image.width, (a.raw.y - b.raw.y) * grid / image.height);
      out.within_1px += px <= 1.0;
      out.max_px = std::max(out.max_px, px);
      ++out.frames;
    }
  }
  return out;
}

nlohmann::json run_demo(const DemoOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto dataset = o.out / "dataset";
  const auto run_dir = o.out / "run";
  const auto cache_dir = o.out / "feature-cache";
  if (o.eval_only && !std::filesystem::exists(run_dir / "model.pt"))
    throw UserError((run_dir / "model.pt").string() + ": --eval-only needs a trained run there");
  std::filesystem::create_directories(o.out);
  if (!std::filesystem::exists(dataset / "meta" / "info.json")) {
    std::fprintf(stderr, "demo: generating the synthetic suite (%d episodes per task) in %s\n",
                 o.episodes_per_task, dataset.c_str());
    sim::SuiteOptions so;
    so.out = dataset;
    so.sim.fps = o.fps;
    so.codec = o.codec;
    so.episodes_per_task = o.episodes_per_task;
    so.seed = o.seed;
    sim::write_suite(so, [](const std::string& msg) { std::fprintf(stderr, "sim: %s\n", msg.c_str()); });
  }
  nlohmann::json stages = {
      {"suite", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
  auto source = open_lerobot_gaze(dataset);
  TrainOptions to;
  to.out = run_dir;
  to.cache_dir = cache_dir;
  to.dataset = std::filesystem::absolute(dataset).string();
  to.seed = o.seed;
  to.progress = o.progress;
  to.instruction_contrast = o.instruction_contrast;
  to.val_fraction = o.val_fraction;
  to.test_fraction = o.test_fraction;
  if (o.clip_dir.empty()) apply_demo_training(to, o);
  int epochs_done = 0;
  if (o.eval_only) {
    if (std::filesystem::exists(run_dir / "checkpoint" / "state.json"))
      epochs_done = read_json_file(run_dir / "checkpoint" / "state.json").value("epochs_done", 0);
    std::fprintf(stderr, "demo: evaluating the existing run %s\n", run_dir.c_str());
  } else {
    std::unique_ptr<model::FrozenEncoders> enc;
    to.encoder_json =
        prepare_encoders({o.clip_dir, "tiny", o.bf16_features}, run_dir, model::default_device(), enc);
    std::fprintf(stderr, "demo: training the predictor (%s encoder)\n", o.clip_dir.empty() ? "tiny" : "CLIP");
    auto tr = train_predictor(*source, *enc, to);
    enc.reset();
    epochs_done = tr.epochs_done;
    stages["features"] = tr.feature_seconds;
    stages["training"] = tr.seconds - tr.feature_seconds;
    std::fprintf(stderr, "demo: %d epochs, best val loss %.4f; choosing the readout on validation\n",
                 tr.epochs_done, tr.best_val_loss);
  }
  auto run = model::load_predictor_run(run_dir, model::default_device());
  if (Split::from_json(run.run.at("split")).test.empty())
    throw UserError((run_dir / "run.json").string() +
                    ": the run has no test episodes (trained before the demo held out a test split); remove "
                    "the run folder and rerun the demo");
  const auto t_readout = std::chrono::steady_clock::now();
  if (!o.eval_only || !run.run.contains("readout")) select_readout(run, *source, cache_dir);
  stages["readout_selection"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_readout).count();
  const double alpha = run.run.at("readout").at("ema_alpha").get<double>();
  std::fprintf(stderr, "demo: EMA alpha %.1f (validation); scoring the test episodes\n", alpha);
  const auto t_eval = std::chrono::steady_clock::now();
  EvalOptions eo;
  eo.cache_dir = cache_dir;
  eo.dataset = to.dataset;
  eo.split = "test";
  auto ev = evaluate_predictor(run, *source, eo);
  const auto swap = t1_swap_rate(run_dir, dataset, cache_dir, "test");
  stages["evaluation"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_eval).count();
  const auto t_precision = std::chrono::steady_clock::now();
  const auto precision = compare_precisions(run_dir, *source, o.precision_episodes_per_task, "test");
  stages["precision_check"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_precision).count();

  nlohmann::json tasks = nlohmann::json::object();
  nlohmann::json checks = nlohmann::json::array();
  bool all_pass = true;
  std::ostringstream txt;
  char line[256];
  std::snprintf(line, sizeof line,
                "gazeprompt demo (seed %llu): predictor on the held-out test episodes (L2 in 2160-px units, "
                "EMA readout, alpha %.1f chosen on validation)\n",
                static_cast<unsigned long long>(o.seed), alpha);
  txt << line;
  std::snprintf(line, sizeof line, "%-6s %10s %10s %10s %7s  %s\n", "task", "predictor", "centre",
                "mean-gaze", "ratio", "check");
  txt << line;
  for (const auto& [task, t] : ev["tasks"].items()) {
    const double l2 = t["l2_2160"], bc = t["baseline_center_l2_2160"], bm = t["baseline_mean_l2_2160"];
    const double threshold = 0.5 * std::min(bc, bm);
    tasks[task] = {{"l2_2160", l2},
                   {"baseline_center_l2_2160", bc},
                   {"baseline_mean_l2_2160", bm},
                   {"threshold_l2_2160", threshold},
                   {"ratio", l2 / threshold},
                   {"n_frames", t["n_frames"]}};
    const bool pass = l2 < threshold;
    all_pass = all_pass && pass;
    std::snprintf(line, sizeof line, "%-6s %10.1f %10.1f %10.1f %7.3f  %s (< half of %.1f)\n", task.c_str(),
                  l2, bc, bm, l2 / threshold, pass ? "PASS" : "FAIL", std::min(bc, bm));
    txt << line;
    checks.push_back({{"name", "l2_below_half_baseline_" + task}, {"pass", pass}, {"detail", line}});
  }
  const bool swap_pass = swap.frames > 0 && swap.rate >= 0.8;
  all_pass = all_pass && swap_pass;
  std::snprintf(line, sizeof line,
                "t1 instruction swap: gaze on the other colour's bowls on %.1f%% of %lld frames before the "
                "first grasp: %s (>= 80%%)\n",
                100.0 * swap.rate, static_cast<long long>(swap.frames), swap_pass ? "PASS" : "FAIL");
  txt << line;
  checks.push_back({{"name", "t1_swap_rate"}, {"pass", swap_pass}, {"detail", line}});
  nlohmann::json bf16_agreement;  // null when nothing was compared
  if (precision.frames > 0) {
    const bool met = precision.fraction() >= 0.99;
    std::snprintf(
        line, sizeof line,
        "measured, not a check: bf16 streaming (%s) vs fp32, raw gaze within 1 px of the 224 grid on "
        "%.2f%% of %lld frames (max %.2f px); target >= 99%%: %s\n",
        precision.kernels.c_str(), 100.0 * precision.fraction(), static_cast<long long>(precision.frames),
        precision.max_px, met ? "met" : "NOT met");
    txt << line;
    bf16_agreement = {{"frames", precision.frames},
                      {"within_1px", precision.within_1px},
                      {"fraction", precision.fraction()},
                      {"max_px", precision.max_px},
                      {"kernels", precision.kernels},
                      {"target", 0.99},
                      {"met", met}};
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::snprintf(line, sizeof line, "overall: %s in %.0f s (run: %s)\n", all_pass ? "PASS" : "FAIL", secs,
                run_dir.c_str());
  txt << line;
  nlohmann::json summary = {{"tasks", tasks},
                            {"seed", o.seed},
                            {"split", "test"},
                            {"test_episodes", ev["episodes"]},
                            {"ema_alpha", alpha},
                            {"readout", run.run.at("readout")},
                            {"t1_swap_rate", swap.rate},
                            {"t1_swap_frames", swap.frames},
                            {"t1_swap_episodes", swap.episodes},
                            {"checks", checks},
                            {"bf16_agreement", bf16_agreement},
                            {"pass", all_pass},
                            {"seconds", secs},
                            {"stage_seconds", stages},
                            {"epochs", epochs_done},
                            {"run", run_dir.string()},
                            {"dataset", dataset.string()}};
  write_json_atomic(o.out / "summary.json", summary);
  write_text_atomic(o.out / "summary.txt", txt.str());
  std::fputs(txt.str().c_str(), stdout);

  analysis::ReportInputs in;
  in.run = run_dir;
  in.dataset_label = dataset.string();
  in.samples_per_task = 4;
  in.leads = analysis::dataset_leads(dataset, analysis::DatasetLeadOptions{});
  if (in.leads.empty()) in.anticipation_note = "No anticipation events were measured on this dataset.";
  write_text_atomic(o.out / "report.html", analysis::render_report(in));
  std::printf("report: %s\n", (o.out / "report.html").c_str());
  return summary;
}

}  // namespace gp::app
