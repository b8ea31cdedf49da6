#include "io/dataset_info.h"

#include <cmath>
#include <sstream>

#include "core/error.h"

namespace gp::io {
namespace {

struct Coverage {
  std::int64_t valid = 0, total = 0;
  void add(const std::map<std::string, Column>& cols) {
    if (auto v = cols.find("observation.gaze_valid"); v != cols.end()) {
      for (double x : v->second.values) valid += x != 0.0 && !std::isnan(x);
      total += static_cast<std::int64_t>(v->second.values.size());
      return;
    }
    auto g = cols.find("observation.gaze");
    if (g == cols.end()) return;
    const Column& c = g->second;
    const std::int64_t n = c.dim ? static_cast<std::int64_t>(c.values.size()) / c.dim : 0;
    for (std::int64_t t = 0; t < n; ++t) {
      bool ok = true;
      for (std::int64_t k = 0; k < c.dim; ++k) ok &= std::isfinite(c.at(t, k));
      valid += ok;
    }
    total += n;
  }
  // null when no frame was read (every episode's columns failed, or no frames).
  nlohmann::json value() const {
    return total ? nlohmann::json(static_cast<double>(valid) / static_cast<double>(total))
                 : nlohmann::json(nullptr);
  }
};

std::string info_file(const LeRobotDataset& ds) { return (ds.root() / "meta" / "info.json").string(); }

// Every numeric column of one episode: read (dtype/shape/index checked by the reader), and
// each column's row count against the episode's length.
std::map<std::string, Column> check_columns(const LeRobotDataset& ds, std::int64_t ep,
                                            std::vector<std::string>& problems) {
  std::map<std::string, Column> cols;
  try {
    cols = ds.read_columns(ep);
  } catch (const UserError& e) {
    problems.push_back(std::string("episode ") + std::to_string(ep) + ": " + e.what());
    return {};
  }
  const std::int64_t length = ds.episode(ep).length;
  for (const auto& [name, c] : cols) {
    const auto rows = c.dim ? static_cast<std::int64_t>(c.values.size()) / c.dim : 0;
    if (rows != length) {
      problems.push_back("episode " + std::to_string(ep) + ": column '" + name + "' has " +
                         std::to_string(rows) + " rows but the episodes metadata says length " +
                         std::to_string(length));
    }
  }
  return cols;
}

// Decodes one camera of one episode (its first frame, or all of them) and compares frame sizes
// and the frame count with the metadata.
void check_video(const LeRobotDataset& ds, std::int64_t ep, const CameraInfo& cam, bool every_frame,
                 std::vector<std::string>& problems) {
  const std::string where = "episode " + std::to_string(ep) + ": camera '" + cam.key + "'";
  try {
    auto reader = ds.open_video(ep, cam.key);
    ImageRGB8 img;
    std::int64_t n = 0;
    while (reader->next(img)) {
      if (img.width != cam.width || img.height != cam.height) {
        problems.push_back(where + ": frame " + std::to_string(n) + " decodes at " +
                           std::to_string(img.width) + "x" + std::to_string(img.height) + " but " +
                           info_file(ds) + " declares " + std::to_string(cam.width) + "x" +
                           std::to_string(cam.height));
        return;
      }
      ++n;
      if (!every_frame) return;
    }
    if (n == 0 && ds.episode(ep).length > 0) problems.push_back(where + ": no frame decodes");
  } catch (const UserError& e) {
    problems.push_back(where + ": " + e.what());
  }
}

}  // namespace

nlohmann::json describe_dataset(const LeRobotDataset& ds, InfoDepth depth) {
  nlohmann::json j;
  j["root"] = ds.root().string();
  j["codebase_version"] = ds.codebase_version();
  j["robot_type"] = ds.info().value("robot_type", nlohmann::json(nullptr));
  j["fps"] = ds.fps();
  j["total_episodes"] = ds.num_episodes();
  j["total_frames"] = ds.total_frames();
  j["features"] = ds.features();
  j["cameras"] = nlohmann::json::array();
  for (const auto& c : ds.cameras()) {
    j["cameras"].push_back({{"key", c.key}, {"width", c.width}, {"height", c.height}, {"codec", c.codec}});
  }
  j["tasks"] = ds.tasks();
  j["depth"] = depth == InfoDepth::kEveryFile ? "every-file" : "summary";

  std::vector<std::string> problems;
  const nlohmann::json& info = ds.info();
  std::int64_t frames = 0;
  for (std::int64_t i = 0; i < ds.num_episodes(); ++i) frames += ds.episode(ds.episode_index_at(i)).length;
  if (info.contains("total_episodes") && info["total_episodes"].is_number_integer() &&
      info["total_episodes"].get<std::int64_t>() != ds.num_episodes()) {
    problems.push_back(info_file(ds) + ": total_episodes is " + info["total_episodes"].dump() +
                       " but the episodes metadata lists " + std::to_string(ds.num_episodes()));
  }
  if (info.contains("total_frames") && info["total_frames"].is_number_integer() &&
      info["total_frames"].get<std::int64_t>() != frames) {
    problems.push_back(info_file(ds) + ": total_frames is " + info["total_frames"].dump() +
                       " but the episodes' lengths add up to " + std::to_string(frames));
  }
  Coverage cov;
  for (std::int64_t i = 0; i < ds.num_episodes(); ++i) {
    const std::int64_t ep = ds.episode_index_at(i);
    cov.add(check_columns(ds, ep, problems));
    for (const auto& cam : ds.cameras()) {
      if (depth == InfoDepth::kEveryFile)
        check_video(ds, ep, cam, true, problems);
      else if (i == 0)
        check_video(ds, ep, cam, false, problems);
    }
  }
  const bool gaze = ds.has_feature("observation.gaze") || ds.has_feature("observation.gaze_valid");
  j["gaze_coverage"] = gaze ? cov.value() : nlohmann::json(nullptr);
  j["problems"] = problems;
  return j;
}

std::string describe_text(const nlohmann::json& s) {
  std::ostringstream o;
  o << "dataset:   " << s["root"].get<std::string>() << "\n";
  o << "version:   " << s["codebase_version"].get<std::string>() << "\n";
  if (s["robot_type"].is_string()) o << "robot:     " << s["robot_type"].get<std::string>() << "\n";
  o << "fps:       " << s["fps"] << "\n";
  o << "episodes:  " << s["total_episodes"] << "\n";
  o << "frames:    " << s["total_frames"] << "\n";
  o << "features:\n";
  for (auto it = s["features"].begin(); it != s["features"].end(); ++it) {
    o << "  " << it.key() << "  " << it.value().value("dtype", std::string("?")) << " "
      << it.value().value("shape", nlohmann::json::array()).dump() << "\n";
  }
  o << "cameras:\n";
  for (const auto& c : s["cameras"]) {
    o << "  " << c["key"].get<std::string>() << "  " << c["width"] << "x" << c["height"] << " "
      << c["codec"].get<std::string>() << "\n";
  }
  o << "tasks:\n";
  for (std::size_t i = 0; i < s["tasks"].size(); ++i)
    o << "  [" << i << "] " << s["tasks"][i].get<std::string>() << "\n";
  o << "gaze coverage: ";
  if (s["gaze_coverage"].is_number()) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.1f%%", 100.0 * s["gaze_coverage"].get<double>());
    o << buf << "\n";
  } else if (s.contains("features") && (s["features"].contains("observation.gaze") ||
                                        s["features"].contains("observation.gaze_valid"))) {
    o << "not measured (no episode's columns read cleanly)\n";
  } else {
    o << "no gaze feature\n";
  }
  const auto problems = s.value("problems", nlohmann::json::array());
  const std::string depth = s.value("depth", std::string("summary"));
  if (problems.empty()) {
    o << (depth == "every-file"
              ? "check:     every file read, no problems\n"
              : "check:     columns of every episode and each camera's first frame agree with "
                "meta/info.json (info --check decodes every frame)\n");
  } else {
    o << "problems (" << problems.size() << "):\n";
    for (const auto& p : problems) o << "  " << p.get<std::string>() << "\n";
  }
  return o.str();
}

}  // namespace gp::io
