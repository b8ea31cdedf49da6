// `gazeprompt bench core`: the paper's small algorithms (src/core).
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "bench/harness.h"
#include "core/blob.h"
#include "core/crosshair.h"
#include "core/cue.h"
#include "core/heatmap.h"
#include "core/kalman.h"

namespace {

// A 224x224 head-camera-like frame: a textured table, a few saturated distractors (blue, green,
// red, yellow patches) and the orange ball (radius 6 px) at `ball`.
gp::ImageRGB8 t6_like_frame(int size, gp::Vec2 ball, unsigned seed) {
  gp::ImageRGB8 img(size, size);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(-12, 12);
  const double r = 6.0 * size / 224.0;
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      std::uint8_t* p = img.view().pixel(x, y);
      int c[3] = {150 + noise(rng), 130 + noise(rng), 110 + noise(rng)};  // wood-ish table
      const double u = static_cast<double>(x) / size, v = static_cast<double>(y) / size;
      if (u > 0.1 && u < 0.25 && v > 0.6 && v < 0.8) c[0] = 40, c[1] = 60, c[2] = 200;  // blue box
      if (u > 0.7 && u < 0.9 && v > 0.1 && v < 0.2) c[0] = 40, c[1] = 170, c[2] = 60;   // green cup
      if (u > 0.4 && u < 0.5 && v > 0.85) c[0] = 200, c[1] = 30, c[2] = 40;             // red mat
      if (u > 0.8 && v > 0.75 && v < 0.85) c[0] = 230, c[1] = 210, c[2] = 40;           // yellow
      const double dx = x + 0.5 - ball.x, dy = y + 0.5 - ball.y;
      if (dx * dx + dy * dy <= r * r) {
        const double shade = 1.0 - 0.35 * std::max(0.0, (dx + dy) / (2 * r));
        for (int k = 0; k < 3; ++k) c[k] = static_cast<int>(gp::kDefaultBallRgb[k] * shade);
      }
      for (int k = 0; k < 3; ++k) p[k] = static_cast<std::uint8_t>(std::clamp(c[k], 0, 255));
    }
  }
  return img;
}

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Times `body` like Reporter::time_ns (wall clock, recorded as `name`), then again by this
// thread's CPU time (recorded as `name`_cpu): on a shared, loaded machine the CPU-time figure
// excludes the time the thread waited for a core.
struct BothNs {
  double wall = 0, cpu = 0;  // medians; 0 when not selected
};

BothNs time_both(gp::bench::Reporter& rep, const std::string& name, const std::function<void()>& body,
                 nlohmann::json extra = nlohmann::json::object()) {
  BothNs out;
  out.wall = rep.time_ns(name, body, extra);
  if (!rep.selected(name + "_cpu")) return out;
  const double t0 = thread_cpu_s();
  std::int64_t loop = 0;
  do {
    body();
    ++loop;
  } while (thread_cpu_s() - t0 < 0.05);
  std::vector<double> samples;
  for (int r = 0; r < 9; ++r) {
    const double a = thread_cpu_s();
    for (std::int64_t i = 0; i < loop; ++i) body();
    samples.push_back((thread_cpu_s() - a) * 1e9 / static_cast<double>(loop));
  }
  extra["clock"] = "CLOCK_THREAD_CPUTIME_ID";
  extra["iterations_per_rep"] = loop;
  rep.record(name + "_cpu", "ns", samples, extra);
  std::sort(samples.begin(), samples.end());
  out.cpu = samples[samples.size() / 2];
  return out;
}

void run_core(gp::bench::Reporter& rep, const std::vector<std::string>& /*args*/) {
  using gp::bench::do_not_optimize;
  {
    gp::ImageRGB8 img = t6_like_frame(224, {100, 90}, 1);
    time_both(rep, "core/crosshair_224",
              [&] {
                do_not_optimize(gp::draw_crosshair(img.view(), {111.3, 97.8}));
              },
              {{"image", "224x224"}});
  }
  {
    gp::ImageRGB8 img(2160, 2160);
    time_both(rep, "core/crosshair_2160",
              [&] {
                do_not_optimize(gp::draw_crosshair(img.view(), {1073.2, 941.7}));
              },
              {{"image", "2160x2160"}});
  }
  {
    const gp::ImageRGB8 frame = t6_like_frame(224, {131.4, 77.6}, 2);
    constexpr double kPaperNs = 4.06e6;
    for (bool simd : {true, false}) {
      gp::BlobDetector det({}, simd);
      if (simd && !det.uses_simd()) continue;
      const BothNs ns =
          time_both(rep, simd ? "core/blob_224" : "core/blob_224_scalar",
                    [&] { do_not_optimize(det.detect(frame.view())); },
                    {{"image", "224x224"}, {"path", simd ? "avx2" : "scalar"}, {"paper_ns", kPaperNs}});
      if (ns.wall > 0) {
        nlohmann::json extra = {{"paper_ms", 4.06},
                                {"note", "paper's 4.06 ms / this run's wall-clock median"}};
        if (ns.cpu > 0) extra["speedup_by_cpu_time"] = kPaperNs / ns.cpu;
        rep.record(simd ? "core/blob_224_speedup_vs_paper" : "core/blob_224_scalar_speedup_vs_paper", "x",
                   {kPaperNs / ns.wall}, extra);
      }
    }
  }
  {
    gp::ConstantVelocityKalman kf;
    kf.step(0.0, gp::Vec2{1000, 1000});
    double t = 0;
    time_both(rep, "core/kalman_update", [&] {
      t += 0.033;
      if (t > 1.0) t = 0.033;  // stay inside the gate: a sawtooth reset is filtered as one jump
      do_not_optimize(kf.step(0.033, gp::Vec2{1000 + 20 * std::sin(t * 7), 1000 + 10 * std::cos(t * 5)}));
    });
  }
  {
    std::vector<float> out(224 * 224);
    time_both(rep, "core/gaussian_target_224",
              [&] {
                gp::gaussian_target({101.3, 77.9}, 16.0, 224, 224, out);
                do_not_optimize(out[0]);
              },
              {{"grid", "224x224"}, {"sigma", 16}});
  }
  {
    std::vector<float> logits(224 * 224);
    std::mt19937 rng(3);
    std::normal_distribution<float> n(0.0f, 3.0f);
    for (float& v : logits) v = n(rng);
    std::vector<float> work = logits;
    time_both(rep, "core/softmax_soft_argmax_224",
              [&] {
                std::copy(logits.begin(), logits.end(), work.begin());
                gp::softmax_inplace(work);
                do_not_optimize(gp::soft_argmax_3x3(work));
              },
              {{"grid", "224x224"}, {"includes", "copy of the logits"}});
    time_both(rep, "core/soft_argmax_224", [&] { do_not_optimize(gp::soft_argmax_3x3(work)); },
              {{"grid", "224x224"}});
  }
  {
    std::vector<gp::ImageRGB8> frames;
    for (int i = 0; i < 8; ++i) frames.push_back(t6_like_frame(224, {60.0 + 4 * i, 100.0 + i}, 10 + i));
    auto cue = gp::make_position_cue("kalman-future");
    int i = 0;
    double t = 0;
    time_both(rep, "core/cue_kalman_future_224",
              [&] {
                t += 0.033;
                if (++i == 8) {
                  i = 0;
                  cue->reset();
                  t = 0;
                }
                do_not_optimize(cue->next(frames[i].view(), t));
              },
              {{"image", "224x224"}, {"includes", "blob detection + Kalman step + extrapolation"}});
  }
}

const bool registered = gp::bench::register_suite(
    "core", "crosshair (224, 2160), blob detector, Kalman update, heatmap target, softmax + soft-argmax",
    run_core);

}  // namespace
