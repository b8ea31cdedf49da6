// Suite "io": LeRobot dataset I/O throughput.
//   gazeprompt bench io [--json]                 builds a temporary dataset, measures it
//   gazeprompt bench io DATASET [--json]         measures an existing dataset
//   gazeprompt bench io write DIR [EPISODES FRAMES SIZE]   writes the benchmark dataset
// Records: io/decode_sequential (frames/s over every camera of every episode, each frame
// decoded once, RGB24 out), io/read_columns (frames/s of numeric columns), io/write (frames/s
// of LeRobotWriter incl. AV1 encoding; only when it writes).
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <string>

#include "bench/harness.h"
#include "io/lerobot.h"

namespace {
namespace fs = std::filesystem;
using clock_type = std::chrono::steady_clock;

double seconds_since(clock_type::time_point t0) {
  return std::chrono::duration<double>(clock_type::now() - t0).count();
}

// A dataset shaped like the synthetic suite's: 3 cameras, 14-D state/action, gaze.
double write_dataset(const fs::path& root, int episodes, int frames, int size) {
  gp::io::DatasetSpec spec;
  spec.fps = 30;
  spec.features = {{"observation.state", "float32", 14, nullptr},
                   {"action", "float32", 14, nullptr},
                   {"observation.gaze", "float32", 2, nlohmann::json::array({"x", "y"})},
                   {"observation.gaze_valid", "bool", 1, nullptr}};
  for (const char* cam : {"observation.images.cam_high", "observation.images.cam_left_wrist",
                          "observation.images.cam_right_wrist"}) {
    spec.cameras.push_back({cam, size, size, ""});
  }
  gp::io::LeRobotWriter w(root, spec);
  gp::ImageRGB8 img(size, size);
  const auto t0 = clock_type::now();
  for (int ep = 0; ep < episodes; ++ep) {
    for (int t = 0; t < frames; ++t) {
      for (int y = 0; y < size; ++y) {
        for (int x = 0; x < size; ++x) {
          std::uint8_t* p = img.view().pixel(x, y);
          const double cx = size * (0.5 + 0.3 * std::sin(0.05 * t + ep)), cy = size * 0.5;
          const bool blob = (x - cx) * (x - cx) + (y - cy) * (y - cy) < size * size / 64.0;
          p[0] = blob ? 230 : static_cast<std::uint8_t>(x * 200 / size);
          p[1] = blob ? 40 : static_cast<std::uint8_t>(y * 200 / size);
          p[2] = static_cast<std::uint8_t>(80 + ep * 20);
        }
      }
      gp::io::FrameData f;
      f.values["observation.state"] = std::vector<double>(14, 0.01 * t);
      f.values["action"] = std::vector<double>(14, 0.02 * t);
      f.values["observation.gaze"] = {size * 0.5, size * 0.5};
      f.values["observation.gaze_valid"] = {1.0};
      for (const auto& c : spec.cameras) f.images[c.key] = img.view();
      w.add_frame(f);
    }
    w.save_episode("benchmark task " + std::to_string(ep % 2));
  }
  w.finalize();
  return static_cast<double>(episodes) * frames / seconds_since(t0);
}

void run_io(gp::bench::Reporter& r, const std::vector<std::string>& args) {
  if (args.size() >= 2 && args[0] == "write") {
    const int episodes = args.size() > 2 ? std::stoi(args[2]) : 4;
    const int frames = args.size() > 3 ? std::stoi(args[3]) : 150;
    const int size = args.size() > 4 ? std::stoi(args[4]) : 224;
    const double fps = write_dataset(args[1], episodes, frames, size);
    r.record("io/write", "frames/s", {fps}, {{"dataset", args[1]}, {"size", size}});
    return;
  }
  fs::path root;
  fs::path tmp;
  if (!args.empty()) {
    root = args[0];
  } else {
    tmp = fs::temp_directory_path() / ("gp_io_bench_" + std::to_string(::getpid()));
    fs::remove_all(tmp);
    fs::create_directories(tmp);
    root = tmp / "ds";
    const double fps = write_dataset(root, 2, 90, 224);
    r.record("io/write", "frames/s", {fps}, {{"size", 224}});
  }
  auto ds = gp::io::LeRobotDataset::open(root);
  const int reps = r.options().repetitions > 0 ? r.options().repetitions : 3;
  std::vector<double> decode, columns;
  std::int64_t frames = 0;
  for (int rep = 0; rep < reps; ++rep) {
    auto t0 = clock_type::now();
    std::int64_t n = 0;
    gp::ImageRGB8 img;
    for (std::int64_t i = 0; i < ds.num_episodes(); ++i) {
      for (const auto& cam : ds.cameras()) {
        auto reader = ds.open_video(ds.episode_index_at(i), cam.key);
        while (reader->next(img)) ++n;
        gp::bench::do_not_optimize(img.data[0]);
      }
    }
    decode.push_back(static_cast<double>(n) / seconds_since(t0));
    frames = n;
    t0 = clock_type::now();
    std::int64_t rows = 0;
    for (std::int64_t i = 0; i < ds.num_episodes(); ++i) {
      auto cols = ds.read_columns(ds.episode_index_at(i));
      rows += static_cast<std::int64_t>(cols.at("index").values.size());
    }
    columns.push_back(static_cast<double>(rows) / seconds_since(t0));
  }
  nlohmann::json extra = {{"dataset", root.string()},
                          {"frames", frames},
                          {"cameras", ds.cameras().size()},
                          {"episodes", ds.num_episodes()}};
  if (!ds.cameras().empty()) {
    extra["width"] = ds.cameras()[0].width;
    extra["height"] = ds.cameras()[0].height;
    extra["codec"] = ds.cameras()[0].codec;
  }
  r.record("io/decode_sequential", "frames/s", decode, extra);
  r.record("io/read_columns", "frames/s", columns, {{"dataset", root.string()}});
  if (!tmp.empty()) fs::remove_all(tmp);
}

const bool registered =
    gp::bench::register_suite("io",
                              "LeRobot dataset I/O: sequential video decode, column reads, writing (args: "
                              "[DATASET] | write DIR [EPISODES FRAMES SIZE])",
                              run_io);

}  // namespace
