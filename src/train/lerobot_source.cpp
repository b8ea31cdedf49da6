#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/json_file.h"
#include "io/lerobot.h"
#include "train/data.h"

namespace gp::train {
namespace {

std::uint64_t fnv(std::uint64_t h, const std::string& s) {
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

std::string file_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class LeRobotGazeSource : public GazeDataSource {
 public:
  LeRobotGazeSource(const std::filesystem::path& root, const std::string& camera)
      : dataset_(io::LeRobotDataset::open(root)) {
    if (!dataset_.has_feature("observation.gaze"))
      throw UserError(root.string() +
                      ": dataset has no 'observation.gaze' feature (a gaze dataset is needed)");
    const auto& cams = dataset_.cameras();
    if (cams.empty()) throw UserError(root.string() + ": dataset has no video feature (head camera)");
    const io::CameraInfo* pick = nullptr;
    if (!camera.empty()) {
      for (const auto& c : cams)
        if (c.key == camera) pick = &c;
      if (!pick) throw UserError(root.string() + ": camera '" + camera + "' not in meta/info.json");
    } else {
      for (const auto& c : cams)
        if (!pick && (c.key.find("high") != std::string::npos || c.key.find("head") != std::string::npos))
          pick = &c;
      if (!pick) pick = &cams.front();
    }
    camera_ = pick->key;
    width_ = pick->width;
    height_ = pick->height;
    if (width_ <= 0 || height_ <= 0)
      throw UserError(root.string() + ": camera '" + camera_ + "' has no size");
    auto truth = read_sim_truth(root);
    for (std::int64_t e = 0; e < dataset_.num_episodes(); ++e) {
      const auto& meta = dataset_.episode(e);
      GazeEpisode ep;
      ep.episode_index = meta.episode_index;
      ep.length = meta.length;
      ep.instruction = meta.tasks.empty() ? "" : meta.tasks.front();
      auto it = truth.find(meta.episode_index);
      if (it != truth.end()) ep.truth = it->second;
      ep.task = sim_truth_task(ep.truth);
      if (ep.task.empty()) ep.task = ep.instruction;
      auto col = dataset_.read_column(meta.episode_index, "observation.gaze");
      if (col.dim != 2)
        throw UserError(root.string() + ": 'observation.gaze' must have 2 values per frame, has " +
                        std::to_string(col.dim));
      const auto n = static_cast<std::int64_t>(col.values.size() / 2);
      if (n != meta.length)
        throw UserError(root.string() + ": episode " + std::to_string(meta.episode_index) + " has " +
                        std::to_string(n) + " gaze rows but length " + std::to_string(meta.length));
      for (std::int64_t f = 0; f < n; ++f) ep.gaze.push_back({col.at(f, 0), col.at(f, 1)});
      episodes_.push_back(std::move(ep));
    }
    std::uint64_t h = 1469598103934665603ull;
    h = fnv(h, file_text(root / "meta" / "info.json"));
    h = fnv(h, file_text(root / "meta" / "sim_truth.json"));
    h = fnv(h, camera_);
    std::vector<std::string> files;
    for (const char* sub : {"data", "videos"}) {
      if (!std::filesystem::exists(root / sub)) continue;
      for (const auto& f : std::filesystem::recursive_directory_iterator(root / sub)) {
        if (!f.is_regular_file()) continue;
        files.push_back(std::filesystem::relative(f.path(), root).string() + ":" +
                        std::to_string(f.file_size()) + ":" +
                        std::to_string(f.last_write_time().time_since_epoch().count()));
      }
    }
    std::sort(files.begin(), files.end());
    for (const auto& f : files) h = fnv(h, f);
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
    identity_ = buf;
  }

  const std::vector<GazeEpisode>& episodes() const override { return episodes_; }
  int width() const override { return width_; }
  int height() const override { return height_; }
  std::string identity() const override { return identity_; }

  std::vector<ImageRGB8> read_frames(std::int64_t episode_index,
                                     const std::vector<std::int64_t>& frames) const override {
    std::vector<ImageRGB8> out;
    if (frames.empty()) return out;
    auto reader = dataset_.open_video(episode_index, camera_);
    ImageRGB8 img;
    std::int64_t f = 0;
    std::size_t next = 0;
    while (next < frames.size() && reader->next(img)) {
      while (next < frames.size() && frames[next] == f) {
        out.push_back(img);
        ++next;
      }
      ++f;
    }
    if (next != frames.size())
      throw UserError(dataset_.root().string() + ": episode " + std::to_string(episode_index) +
                      " video of '" + camera_ + "' has only " + std::to_string(f) + " frames, frame " +
                      std::to_string(frames[next]) + " requested");
    return out;
  }

 private:
  io::LeRobotDataset dataset_;
  std::string camera_;
  int width_ = 0, height_ = 0;
  std::string identity_;
  std::vector<GazeEpisode> episodes_;
};

}  // namespace

std::map<std::int64_t, nlohmann::json> read_sim_truth(const std::filesystem::path& root) {
  std::map<std::int64_t, nlohmann::json> out;
  const auto path = root / "meta" / "sim_truth.json";
  if (!std::filesystem::exists(path)) return out;
  auto j = read_json_file(path);
  const nlohmann::json* list = nullptr;
  if (j.is_array())
    list = &j;
  else if (j.is_object() && j.contains("episodes") && j["episodes"].is_array())
    list = &j["episodes"];
  if (list) {
    std::int64_t pos = 0;
    for (const auto& e : *list) {
      const auto idx =
          (e.is_object() && e.contains("episode_index") && e["episode_index"].is_number_integer())
              ? e["episode_index"].get<std::int64_t>()
              : pos;
      out[idx] = e;
      ++pos;
    }
  } else if (j.is_object()) {
    for (const auto& [k, v] : j.items()) {
      try {
        out[std::stoll(k)] = v;
      } catch (const std::exception&) {
      }
    }
  }
  return out;
}

std::unique_ptr<GazeDataSource> open_lerobot_gaze(const std::filesystem::path& root,
                                                  const std::string& camera) {
  return std::make_unique<LeRobotGazeSource>(root, camera);
}

}  // namespace gp::train
