// Suite "sim": synthetic episode generation speed (planning + gaze, rendering, whole dataset).
#include <chrono>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "bench/harness.h"
#include "sim/episode.h"
#include "sim/world.h"
#ifdef GP_SIM_HAVE_IO
#include "sim/suite.h"
#endif

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

const bool registered = gp::bench::register_suite(
    "sim", "synthetic suite: plan, render and write frames/s",
    [](gp::bench::Reporter& r, const std::vector<std::string>&) {
      const int reps = r.options().repetitions > 0 ? r.options().repetitions : 3;
      if (r.selected("sim_plan_t3")) {
        std::vector<double> fps;
        for (int k = 0; k < reps; ++k) {
          const auto t0 = std::chrono::steady_clock::now();
          const auto d = gp::sim::generate_episode(gp::sim::TaskId::kT3, 1000 + k);
          fps.push_back(d.length / seconds_since(t0));
        }
        r.record("sim_plan_t3", "frames/s", fps, {{"what", "plan + state + gaze + Kalman, no images"}});
      }
      // The closed-loop world: one step of dynamics plus rendering the three views, per task.
      if (r.selected("sim_env_step")) {
        for (auto task : gp::sim::all_tasks()) {
          std::vector<double> sps;
          for (int k = 0; k < reps; ++k) {
            const std::uint64_t seed = gp::sim::episode_seed(gp::sim::kFirstEvalSeed, task, k);
            const gp::sim::Expert expert(task, seed);
            gp::sim::World world(task, seed);
            gp::sim::FrameImages images;
            const auto t0 = std::chrono::steady_clock::now();
            while (!world.done()) {
              world.step(expert.action(world.steps()));
              world.render(images);
              gp::bench::do_not_optimize(images.head.data[0]);
            }
            sps.push_back(world.steps() / seconds_since(t0));
          }
          r.record("sim_env_step_" + gp::sim::task_key(task), "steps/s", sps,
                   {{"what", "World::step + render (224 head, 2x 128x96 wrist), one thread"}});
        }
      }
      if (r.selected("sim_render_all_tasks")) {
        std::vector<double> fps;
        for (int k = 0; k < reps; ++k) {
          long long frames = 0;
          const auto t0 = std::chrono::steady_clock::now();
          for (auto task : gp::sim::all_tasks()) {
            const auto d = gp::sim::generate_episode(
                task, 2000 + k, {},
                [](int, const gp::sim::FrameImages& im) { gp::bench::do_not_optimize(im.head.data[0]); });
            frames += d.length;
          }
          fps.push_back(frames / seconds_since(t0));
        }
        r.record("sim_render_all_tasks", "frames/s", fps,
                 {{"what", "one episode per task, 224 head + 2 wrist views"}});
      }
      // Not a timing: how far the recorded gaze is from the trivial baselines the predictor must
      // beat, next to the noise floor (filtered gaze vs where the eye pointed), per task.
      for (auto task : gp::sim::all_tasks()) {
        const std::string name = "sim_gaze_baselines_" + gp::sim::task_key(task);
        if (!r.selected(name)) continue;
        std::vector<gp::sim::EpisodeData> eps;
        double mx = 0, my = 0;
        long long n = 0;
        for (int k = 0; k < 8; ++k) {
          eps.push_back(gp::sim::EpisodeGenerator(task, gp::sim::episode_seed(0, task, k)).data());
          for (const auto& g : eps.back().gaze) mx += g.x, my += g.y, ++n;
        }
        mx /= n;
        my /= n;
        double centre = 0, mean = 0, floor = 0;
        for (const auto& d : eps)
          for (int i = 0; i < d.length; ++i) {
            const auto& g = d.gaze[i];
            centre += std::hypot(g.x - 112.0, g.y - 112.0);
            mean += std::hypot(g.x - mx, g.y - my);
            floor += std::hypot(g.x - d.gaze_true[i].x, g.y - d.gaze_true[i].y);
          }
        r.record(name, "px@224", {floor / n},
                 {{"what", "mean |filtered gaze - true eye| (noise floor); baselines alongside"},
                  {"centre_baseline_px", centre / n},
                  {"mean_gaze_baseline_px", mean / n},
                  {"episodes", 8},
                  {"frames", n}});
      }
#ifdef GP_SIM_HAVE_IO
      for (const auto codec : {gp::io::VideoCodec::kAv1, gp::io::VideoCodec::kH264}) {
        const bool av1 = codec == gp::io::VideoCodec::kAv1;
        const std::string name = av1 ? "sim_write_suite" : "sim_write_suite_h264";
        if (!r.selected(name)) continue;
        std::vector<double> fps;
        for (int k = 0; k < reps; ++k) {
          gp::sim::SuiteOptions so;
          so.out = std::filesystem::temp_directory_path() / ("gp_sim_bench_" + std::to_string(k));
          std::filesystem::remove_all(so.out);
          so.episodes_per_task = 1;
          so.seed = 3000 + k;
          so.codec = codec;
          const auto s = gp::sim::write_suite(so);
          fps.push_back(s.frames / s.seconds);
          std::filesystem::remove_all(so.out);
        }
        r.record(name, "frames/s", fps,
                 {{"what", std::string("6 tasks x 1 episode, ") + (av1 ? "AV1" : "H.264") +
                               ", whole dataset written"}});
      }
#endif
    });

}  // namespace
