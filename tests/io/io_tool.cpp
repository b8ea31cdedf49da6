// Test helper for the interop tests (not installed):
//   io_tool write OUT EPISODES [av1|h264] [v3.0|v2.1]  writes the small 3-camera fixture dataset
//   io_tool dump DATASET OUTDIR           writes columns.json and raw RGB frames per camera
// The dump holds every numeric column of every episode and, per camera and episode, the
// decoded frames as <OUTDIR>/<camera>_ep<N>.rgb ([frames, H, W, 3] uint8, row-major).
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "core/error.h"
#include "io/lerobot.h"
#include "test_util.h"

int main(int argc, char** argv) {
  using namespace gp::io;
  try {
    if (argc >= 4 && std::strcmp(argv[1], "write") == 0) {
      const VideoCodec codec =
          argc >= 5 && std::strcmp(argv[4], "h264") == 0 ? VideoCodec::kH264 : VideoCodec::kAv1;
      testing::write_small(argv[2], std::stoi(argv[3]), 3, codec, argc >= 6 ? argv[5] : "v3.0");
      return 0;
    }
    if (argc == 4 && std::strcmp(argv[1], "dump") == 0) {
      auto ds = LeRobotDataset::open(argv[2]);
      const std::filesystem::path out = argv[3];
      std::filesystem::create_directories(out);
      nlohmann::json j = nlohmann::json::object();
      for (std::int64_t i = 0; i < ds.num_episodes(); ++i) {
        const std::int64_t ep = ds.episode_index_at(i);
        nlohmann::json e;
        e["tasks"] = ds.episode(ep).tasks;
        e["length"] = ds.episode(ep).length;
        for (const auto& [name, col] : ds.read_columns(ep))
          e["columns"][name] = {{"dim", col.dim}, {"values", col.values}};
        for (const auto& cam : ds.cameras()) {
          auto r = ds.open_video(ep, cam.key);
          std::ofstream f(out / (cam.key + "_ep" + std::to_string(ep) + ".rgb"), std::ios::binary);
          gp::ImageRGB8 img;
          while (r->next(img))
            f.write(reinterpret_cast<const char*>(img.data.data()),
                    static_cast<std::streamsize>(img.data.size()));
          e["frames"][cam.key] = r->frames_read();
        }
        j[std::to_string(ep)] = e;
      }
      std::ofstream(out / "columns.json") << j.dump();
      return 0;
    }
    std::fprintf(stderr,
                 "usage: io_tool write OUT EPISODES [av1|h264] [v3.0|v2.1] | io_tool dump DATASET OUTDIR\n");
    return 2;
  } catch (const gp::UserError& e) {
    std::fprintf(stderr, "io_tool: error: %s\n", e.what());
    return 1;
  }
}
