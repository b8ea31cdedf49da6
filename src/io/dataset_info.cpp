#include "io/dataset_info.h"

#include <cmath>
#include <sstream>

namespace gp::io {

nlohmann::json gaze_coverage(const LeRobotDataset& ds) {
  const bool has_valid = ds.has_feature("observation.gaze_valid");
  if (!has_valid && !ds.has_feature("observation.gaze")) return nullptr;
  std::int64_t valid = 0, total = 0;
  for (std::int64_t i = 0; i < ds.num_episodes(); ++i) {
    const std::int64_t ep = ds.episode_index_at(i);
    if (has_valid) {
      const Column c = ds.read_column(ep, "observation.gaze_valid");
      for (double v : c.values) valid += v != 0.0 && !std::isnan(v);
      total += static_cast<std::int64_t>(c.values.size());
    } else {
      const Column c = ds.read_column(ep, "observation.gaze");
      const std::int64_t n = c.dim ? static_cast<std::int64_t>(c.values.size()) / c.dim : 0;
      for (std::int64_t t = 0; t < n; ++t) {
        bool ok = true;
        for (std::int64_t k = 0; k < c.dim; ++k) ok &= std::isfinite(c.at(t, k));
        valid += ok;
      }
      total += n;
    }
  }
  return total ? static_cast<double>(valid) / static_cast<double>(total) : 0.0;
}

nlohmann::json describe_dataset(const LeRobotDataset& ds) {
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
  j["gaze_coverage"] = gaze_coverage(ds);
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
  for (std::size_t i = 0; i < s["tasks"].size(); ++i) o << "  [" << i << "] " << s["tasks"][i].get<std::string>() << "\n";
  o << "gaze coverage: ";
  if (s["gaze_coverage"].is_number()) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.1f%%", 100.0 * s["gaze_coverage"].get<double>());
    o << buf << "\n";
  } else {
    o << "no gaze feature\n";
  }
  return o.str();
}

}  // namespace gp::io
