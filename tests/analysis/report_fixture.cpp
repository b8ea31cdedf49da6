#include "report_fixture.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "io/png.h"

namespace gp::analysis::testing {
namespace fs = std::filesystem;

namespace {

// A synthetic 224x224 head view: a table gradient with a few coloured discs.
ImageRGB8 frame(int seed, double bx, double by) {
  ImageRGB8 im(224, 224);
  for (int y = 0; y < 224; ++y) {
    for (int x = 0; x < 224; ++x) {
      std::uint8_t* p = &im.data[3 * (y * 224 + x)];
      p[0] = static_cast<std::uint8_t>(120 + y / 4);
      p[1] = static_cast<std::uint8_t>(100 + y / 5);
      p[2] = static_cast<std::uint8_t>(80 + x / 8);
      const double discs[3][2] = {{bx, by}, {60.0 + 7 * seed, 160.0}, {170.0, 60.0 + 5 * seed}};
      const std::uint8_t colours[3][3] = {{200, 40, 40}, {230, 200, 40}, {60, 90, 200}};
      for (int d = 0; d < 3; ++d) {
        if (std::hypot(x + 0.5 - discs[d][0], y + 0.5 - discs[d][1]) < 14) {
          for (int c = 0; c < 3; ++c) p[c] = colours[d][c];
        }
      }
    }
  }
  return im;
}

// A heatmap rendered as an RGB image (black = 0, through magenta to yellow-white).
ImageRGB8 heatmap(double cx, double cy, double sigma) {
  ImageRGB8 im(224, 224);
  for (int y = 0; y < 224; ++y) {
    for (int x = 0; x < 224; ++x) {
      const double v = std::exp(-((x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - cy) * (y + 0.5 - cy)) /
                                (2 * sigma * sigma));
      std::uint8_t* p = &im.data[3 * (y * 224 + x)];
      p[0] = static_cast<std::uint8_t>(255 * std::min(1.0, 1.6 * v));
      p[1] = static_cast<std::uint8_t>(255 * std::max(0.0, 1.6 * v - 0.6));
      p[2] = static_cast<std::uint8_t>(255 * std::min(1.0, 0.8 * v + 0.2 * v * v));
    }
  }
  return im;
}

}  // namespace

void write_run_fixture(const fs::path& run) {
  fs::create_directories(run / "eval_samples");
  {
    std::ofstream m(run / "metrics.jsonl");
    int step = 0;
    for (int epoch = 0; epoch < 30; ++epoch) {
      for (int k = 0; k < 10; ++k, ++step) {
        const double loss = 9.5 - 1.2 * std::log1p(step / 20.0) + 0.08 * std::sin(step * 1.7);
        m << nlohmann::json{{"kind", "step"}, {"step", step}, {"epoch", epoch}, {"loss", loss}, {"lr", 1e-4}}
                 .dump()
          << "\n";
      }
      const double train = 9.4 - 1.2 * std::log1p(step / 20.0);
      m << nlohmann::json{{"kind", "epoch"},
                          {"epoch", epoch},
                          {"train_loss", train},
                          {"val_loss", train + 0.15 + 0.004 * epoch},
                          {"seconds", 12.5}}
               .dump()
        << "\n";
    }
  }
  // Per-task errors of tab:sigma (sigma 16) against two plausible baselines.
  const std::vector<std::pair<std::string, double>> tasks = {
      {"bowls", 65.3}, {"cubes", 105.3}, {"bus", 92.4}, {"towel", 61.5}, {"insert", 90.6}, {"catch", 165.8}};
  nlohmann::json eval;
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    const double e = tasks[i].second;
    eval["tasks"][tasks[i].first] = {{"n_frames", 900 + 50 * i},
                                     {"l2_2160", e},
                                     {"l2_224", e * 224 / 2160},
                                     {"l2_2160_raw", e * 1.08},
                                     {"l2_224_raw", e * 1.08 * 224 / 2160},
                                     {"baseline_center_l2_2160", 420.0 + 20 * i},
                                     {"baseline_mean_l2_2160", 350.0 + 15 * i}};
  }
  eval["mean"] = {{"n_frames", 5850},
                  {"l2_2160", 96.8},
                  {"l2_224", 10.0},
                  {"l2_2160_raw", 104.5},
                  {"baseline_center_l2_2160", 470.0},
                  {"baseline_mean_l2_2160", 387.5}};
  eval["confidence_bins"] = nlohmann::json::array();
  for (int i = 0; i < 10; ++i) {
    const bool empty = i < 2;
    eval["confidence_bins"].push_back(
        {{"lo", i / 10.0},
         {"hi", (i + 1) / 10.0},
         {"n_frames", empty ? 0 : 100 * i},
         {"l2_2160", empty ? nlohmann::json(nullptr) : nlohmann::json(200.0 - 15 * i)},
         {"l2_2160_raw", empty ? nlohmann::json(nullptr) : nlohmann::json(220.0 - 15 * i)}});
  }
  std::ofstream(run / "eval.json") << eval.dump(2);
  nlohmann::json sweep = nlohmann::json::array();
  const double sigma_table[4][7] = {{4, 180.3, 94.4, 79.2, 105.4, 98.0, 62.5},
                                    {8, 179.3, 95.7, 70.7, 117.5, 94.7, 54.1},
                                    {16, 165.8, 90.6, 65.3, 105.3, 92.4, 61.5},
                                    {24, 167.2, 99.2, 67.1, 111.2, 90.0, 62.2}};
  const char* names[6] = {"catch", "insert", "bowls", "cubes", "bus", "towel"};
  for (const auto& row : sigma_table) {
    nlohmann::json t;
    double sum = 0;
    for (int k = 0; k < 6; ++k) {
      t[names[k]] = row[k + 1];
      sum += row[k + 1];
    }
    sweep.push_back({{"sigma", row[0]}, {"mean_l2_2160", sum / 6}, {"tasks", t}});
  }
  std::ofstream(run / "sigma_sweep.json") << sweep.dump(2);
  nlohmann::json samples = nlohmann::json::array();
  std::mt19937 rng(5);
  std::normal_distribution<double> err(0.0, 8.0);
  for (const char* task : {"bowls", "catch"}) {
    for (int i = 0; i < 4; ++i) {
      const double bx = 70.0 + 30 * i, by = 100.0 + 10 * i;
      const double px = bx + err(rng), py = by + err(rng);
      const std::string stem = std::string(task) + "_" + std::to_string(i);
      io::write_png((run / "eval_samples" / (stem + ".png")).string(), frame(i, bx, by).view());
      io::write_png((run / "eval_samples" / (stem + "_heat.png")).string(), heatmap(px, py, 14.0).view());
      samples.push_back({{"task", task},
                         {"episode", 3 + i},
                         {"frame_index", 40 * i},
                         {"image", "eval_samples/" + stem + ".png"},
                         {"heatmap", "eval_samples/" + stem + "_heat.png"},
                         {"gaze_true", {bx, by}},
                         {"gaze_pred", {px, py}}});
    }
  }
  std::ofstream(run / "eval_samples.json") << samples.dump(2);
}

// Highest Fold Towel stage reached by the failed rollouts of each method, so that the stage
// curves are fig:stagewise (a): vanilla 90 70 62 62 52 42, aux-loss 90 78 58 56 26 20,
// gaze-prompt 90 70 50 48 44 44 (percent of 50 reaching stages 1..6).
int towel_stage(int method, int failed_index) {
  static const int counts[3][6] = {
      {5, 10, 4, 0, 5, 5}, {5, 6, 10, 1, 15, 3}, {5, 10, 10, 1, 2, 0}};  // stages 0..5
  int k = failed_index;
  for (int stage = 0; stage < 6; ++stage) {
    if (k < counts[method][stage]) return stage;
    k -= counts[method][stage];
  }
  return 5;
}

void write_rollouts_fixture(const fs::path& csv) {
  std::ofstream out(csv);
  out << "method,task,success,stage\n";
  const int s[6][3] = {{19, 30, 36}, {15, 22, 26}, {8, 4, 22}, {21, 10, 22}, {9, 22, 36}, {7, 12, 26}};
  const char* methods[3] = {"vanilla", "aux-loss", "gaze-prompt"};
  for (int t = 0; t < 6; ++t) {
    for (int m = 0; m < 3; ++m) {
      for (int i = 0; i < 50; ++i) {
        const bool ok = i < s[t][m];
        out << methods[m] << ",T" << t + 1 << "," << ok << ",";
        if (t == 3) out << (ok ? 6 : towel_stage(m, i - s[t][m]));  // Fold Towel stages (fig:stagewise (a))
        out << "\n";
      }
    }
  }
}

std::vector<LeadSample> lead_fixture() {
  std::vector<LeadSample> v;
  std::mt19937 rng(9);
  std::normal_distribution<double> move(949, 300), grasp(1667, 400), release(933, 300);
  for (int e = 0; e < 60; ++e) {
    v.push_back({"catch", e, LeadKind::kMovement, 100,
                 e % 10 == 0 ? std::nullopt : std::optional<double>(move(rng)), "", std::nullopt});
    v.push_back({"bus", e, LeadKind::kGrasp, 100, grasp(rng), "", std::nullopt});
    v.push_back({"bus", e, LeadKind::kRelease, 200, release(rng), "", std::nullopt});
  }
  return v;
}

}  // namespace gp::analysis::testing
