#include "policy/policy_data.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "io/lerobot.h"
#include "prompt/export.h"
#include "train/data.h"

namespace gp::policy {

namespace {

// HWC uint8 -> the CHW slice `dst` ([3,H,W] contiguous).
void copy_chw(const ImageRGB8& img, std::uint8_t* dst) {
  const std::size_t plane = static_cast<std::size_t>(img.width) * img.height;
  const std::uint8_t* s = img.data.data();
  for (std::size_t i = 0; i < plane; ++i) {
    dst[i] = s[3 * i];
    dst[plane + i] = s[3 * i + 1];
    dst[2 * plane + i] = s[3 * i + 2];
  }
}

const io::CameraInfo& camera(const io::LeRobotDataset& ds, const std::string& key) {
  for (const auto& c : ds.cameras())
    if (c.key == key) return c;
  throw UserError(ds.root().string() + ": the policy needs camera '" + key + "', which the dataset lacks");
}

// Bytes /proc/meminfo reports as MemAvailable; 0 when it cannot be read.
std::uint64_t available_memory() {
  std::ifstream in("/proc/meminfo");
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string key;
    std::uint64_t kb = 0;
    if (ls >> key >> kb && key == "MemAvailable:") return kb * 1024;
  }
  return 0;
}

std::string gigabytes(std::uint64_t bytes) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f GB", static_cast<double>(bytes) / 1e9);
  return b;
}

// Decodes the frames t = 0, stride, 2*stride, ... of one episode's camera into rows first, first + 1, ...
void decode_camera(const io::LeRobotDataset& ds, std::int64_t ep, const std::string& key, std::int64_t length,
                   int stride, torch::Tensor& out, std::int64_t first) {
  auto reader = ds.open_video(ep, key);
  ImageRGB8 img;
  const std::size_t frame_bytes = static_cast<std::size_t>(out.size(1) * out.size(2) * out.size(3));
  auto* base = out.data_ptr<std::uint8_t>();
  for (std::int64_t t = 0; t < length; ++t) {
    if (!reader->next(img))
      throw UserError(ds.root().string() + ": episode " + std::to_string(ep) + " camera " + key + " has " +
                      std::to_string(t) + " frames, the episode " + std::to_string(length));
    if (img.width != out.size(3) || img.height != out.size(2))
      throw UserError(ds.root().string() + ": episode " + std::to_string(ep) + " camera " + key +
                      " frame is " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                      ", info.json says " + std::to_string(out.size(3)) + "x" + std::to_string(out.size(2)));
    if (t % stride == 0) copy_chw(img, base + static_cast<std::size_t>(first + t / stride) * frame_bytes);
  }
}

}  // namespace

PolicyData load_policy_data(const std::filesystem::path& root, const LoadOptions& options) {
  return load_policy_data(std::vector<std::filesystem::path>{root}, options);
}

PolicyData load_policy_data(const std::vector<std::filesystem::path>& roots, const LoadOptions& options) {
  if (roots.empty()) throw UserError("no dataset to load");
  struct Source {
    io::LeRobotDataset ds;
    std::map<std::int64_t, nlohmann::json> truth;
    bool stored_heatmap = false;
  };
  std::vector<Source> sources;
  const int g = options.gaze_grid;
  for (const auto& root : roots) {
    Source src{io::LeRobotDataset::open(root), train::read_sim_truth(root), false};
    const auto& ds = src.ds;
    for (const char* f : {"observation.state", "action"})
      if (!ds.has_feature(f)) throw UserError(root.string() + ": the policy needs feature '" + f + "'");
    const auto& left = camera(ds, kLeftKey);
    const auto& right = camera(ds, kRightKey);
    camera(ds, kHeadKey);
    if (left.width != right.width || left.height != right.height)
      throw UserError(root.string() + ": the two wrist cameras differ in size");
    src.stored_heatmap = g > 0 && ds.has_feature("observation.gaze_heatmap") &&
                         ds.features()["observation.gaze_heatmap"].value("shape", nlohmann::json::array()) ==
                             nlohmann::json::array({g * g});
    if (g > 0 && !src.stored_heatmap && !ds.has_feature("observation.gaze"))
      throw UserError(root.string() +
                      ": the aux-loss needs 'observation.gaze' (or 'observation.gaze_heatmap' with " +
                      std::to_string(g * g) + " values)");
    if (!sources.empty()) {
      const auto& first = sources.front().ds;
      for (const char* key : {kHeadKey, kLeftKey})
        if (camera(ds, key).width != camera(first, key).width ||
            camera(ds, key).height != camera(first, key).height)
          throw UserError(root.string() + ": camera " + key + " differs in size from " +
                          first.root().string() + "'s");
      if (ds.fps() != first.fps())
        throw UserError(root.string() + ": " + std::to_string(ds.fps()) + " fps, " + first.root().string() +
                        " has " + std::to_string(first.fps()));
    }
    sources.push_back(std::move(src));
  }
  const auto& head = camera(sources.front().ds, kHeadKey);
  const auto& left = camera(sources.front().ds, kLeftKey);
  const std::string names = [&] {
    std::string n;
    for (const auto& r : roots) n += (n.empty() ? "" : ", ") + r.string();
    return n;
  }();

  if (options.frame_stride < 1)
    throw UserError("frame stride must be >= 1, got " + std::to_string(options.frame_stride));
  PolicyData d;
  d.root = roots.front();
  d.fps = sources.front().ds.fps();
  d.frame_stride = options.frame_stride;
  std::int64_t total = 0, kept = 0;
  std::vector<std::int64_t> image_first;
  std::vector<std::size_t> source_of;
  for (std::size_t k = 0; k < sources.size(); ++k) {
    const auto& ds = sources[k].ds;
    for (std::int64_t i = 0; i < ds.num_episodes(); ++i) {
      const auto& m = ds.episode(ds.episode_index_at(i));
      PolicyEpisode e;
      e.source = static_cast<int>(k);
      e.episode_index = m.episode_index;
      e.instruction = m.tasks.empty() ? std::string() : m.tasks.front();
      auto it = sources[k].truth.find(m.episode_index);
      e.task = it != sources[k].truth.end() ? train::sim_truth_task(it->second) : "";
      if (e.task.empty()) e.task = e.instruction;
      if (!options.tasks.empty() &&
          std::find(options.tasks.begin(), options.tasks.end(), e.task) == options.tasks.end())
        continue;
      e.first = total;
      e.length = m.length;
      total += m.length;
      image_first.push_back(kept);
      kept += (m.length + d.frame_stride - 1) / d.frame_stride;
      d.episodes.push_back(e);
    }
  }
  if (d.episodes.empty()) throw UserError(names + ": no episode of the requested tasks");

  const std::uint64_t image_bytes =
      static_cast<std::uint64_t>(kept) * 3 *
      (static_cast<std::uint64_t>(head.width) * head.height + 2ull * left.width * left.height);
  const std::uint64_t limit = options.memory_limit > 0
                                  ? options.memory_limit
                                  : static_cast<std::uint64_t>(0.9 * static_cast<double>(available_memory()));
  if (limit > 0 && image_bytes > limit)
    throw UserError(names + ": the images of " + std::to_string(kept) + " frames (frame stride " +
                    std::to_string(d.frame_stride) + ") need " + gigabytes(image_bytes) + "; the limit is " +
                    gigabytes(limit) + (options.memory_limit > 0 ? "" : " (90% of the memory available)") +
                    ": raise the frame stride or train on fewer tasks or episodes");

  const auto u8 = torch::TensorOptions().dtype(torch::kUInt8);
  d.head = torch::empty({kept, 3, head.height, head.width}, u8);
  d.left = torch::empty({kept, 3, left.height, left.width}, u8);
  d.right = torch::empty({kept, 3, left.height, left.width}, u8);
  d.image_row = torch::full({total}, -1, torch::kInt64);
  {
    auto* ir = d.image_row.data_ptr<std::int64_t>();
    for (std::size_t i = 0; i < d.episodes.size(); ++i)
      for (std::int64_t t = 0; t < d.episodes[i].length; t += d.frame_stride)
        ir[d.episodes[i].first + t] = image_first[i] + t / d.frame_stride;
  }
  d.state = torch::empty({total, 14});
  d.action = torch::empty({total, 14});
  if (g > 0) d.gaze_target = torch::zeros({total, static_cast<std::int64_t>(g) * g});
  d.frame_instruction.resize(static_cast<std::size_t>(total));
  std::map<std::string, std::int32_t> instruction_index;

  std::int64_t done = 0;
  for (std::size_t i = 0; i < d.episodes.size(); ++i) {
    const auto& e = d.episodes[i];
    const auto& ds = sources[static_cast<std::size_t>(e.source)].ds;
    const std::string root = ds.root().string();
    const bool stored_heatmap = sources[static_cast<std::size_t>(e.source)].stored_heatmap;
    const auto cols = ds.read_columns(e.episode_index);
    auto fill = [&](const char* name, torch::Tensor& dst) {
      const io::Column& c = cols.at(name);
      if (c.dim != 14)
        throw UserError(root + ": '" + name + "' has " + std::to_string(c.dim) +
                        " values, the policy needs 14");
      auto* p = dst.data_ptr<float>() + e.first * 14;
      for (std::int64_t k = 0; k < e.length * 14; ++k) {
        const double v = c.values[static_cast<std::size_t>(k)];
        if (!std::isfinite(v))
          throw UserError(root + ": episode " + std::to_string(e.episode_index) + " '" + name +
                          "' holds a non-finite value");
        p[k] = static_cast<float>(v);
      }
    };
    fill("observation.state", d.state);
    fill("action", d.action);
    if (g > 0) {
      auto* p = d.gaze_target.data_ptr<float>() + e.first * g * g;
      if (stored_heatmap) {
        const io::Column& c = cols.at("observation.gaze_heatmap");
        for (std::int64_t k = 0; k < e.length * g * g; ++k)
          p[k] = static_cast<float>(c.values[static_cast<std::size_t>(k)]);
      } else {
        const io::Column& gz = cols.at("observation.gaze");
        auto valid = cols.find("observation.gaze_valid");
        for (std::int64_t t = 0; t < e.length; ++t) {
          std::optional<Vec2> pt;
          const bool ok = valid == cols.end() || valid->second.at(t) != 0.0;
          if (ok && std::isfinite(gz.at(t, 0)) && std::isfinite(gz.at(t, 1)))
            pt = Vec2{gz.at(t, 0), gz.at(t, 1)};
          const auto h = prompt::gaze_heatmap(pt, head.width, head.height, g, 1.0);
          std::copy(h.begin(), h.end(), p + t * g * g);
        }
      }
    }
    auto [it, added] =
        instruction_index.emplace(e.instruction, static_cast<std::int32_t>(d.instructions.size()));
    if (added) d.instructions.push_back(e.instruction);
    std::fill(d.frame_instruction.begin() + e.first, d.frame_instruction.begin() + e.first + e.length,
              it->second);
    decode_camera(ds, e.episode_index, kHeadKey, e.length, d.frame_stride, d.head, image_first[i]);
    decode_camera(ds, e.episode_index, kLeftKey, e.length, d.frame_stride, d.left, image_first[i]);
    decode_camera(ds, e.episode_index, kRightKey, e.length, d.frame_stride, d.right, image_first[i]);
    if (options.progress) options.progress(++done, static_cast<std::int64_t>(d.episodes.size()));
  }
  return d;
}

nlohmann::json NormStats::to_json() const {
  return {{"state_mean", state_mean},
          {"state_std", state_std},
          {"action_mean", action_mean},
          {"action_std", action_std}};
}

NormStats NormStats::from_json(const nlohmann::json& j, const std::string& source) {
  NormStats s;
  auto get = [&](const char* key, std::vector<float>& v) {
    if (!j.contains(key) || !j[key].is_array() || j[key].size() != 14)
      throw UserError(source + ": field 'norm." + std::string(key) + "' must be an array of 14 numbers");
    for (const auto& x : j[key]) {
      if (!x.is_number())
        throw UserError(source + ": field 'norm." + std::string(key) + "' must hold numbers");
      v.push_back(x.get<float>());
    }
  };
  get("state_mean", s.state_mean);
  get("state_std", s.state_std);
  get("action_mean", s.action_mean);
  get("action_std", s.action_std);
  return s;
}

NormStats compute_norm_stats(const PolicyData& data, const std::vector<std::int64_t>& positions,
                             const torch::Tensor& delta_mask, const torch::Tensor& chunk_rows) {
  std::vector<torch::Tensor> st, ac;
  for (auto p : positions) {
    const auto& e = data.episodes[static_cast<std::size_t>(p)];
    st.push_back(data.state.narrow(0, e.first, e.length));
    const auto rows = chunk_rows.narrow(0, e.first, e.length);  // [L,H]
    const auto targets = data.action.index_select(0, rows.flatten()).view({e.length, rows.size(1), 14}) -
                         (delta_mask * data.state.narrow(0, e.first, e.length)).unsqueeze(1);  // [L,H,14]
    ac.push_back(targets.reshape({-1, 14}));
  }
  auto to_vec = [](const torch::Tensor& t) {
    auto c = t.contiguous();
    return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  };
  const auto s = torch::cat(st), a = torch::cat(ac);
  NormStats n;
  n.state_mean = to_vec(s.mean(0));
  n.state_std = to_vec(s.std(0).clamp_min(1e-3));
  n.action_mean = to_vec(a.mean(0));
  n.action_std = to_vec(a.std(0).clamp_min(1e-3));
  return n;
}

torch::Tensor chunk_rows(const PolicyData& data, int horizon) {
  auto rows = torch::empty({data.frames(), horizon}, torch::kInt64);
  const auto base = torch::arange(0, horizon, torch::kInt64);
  for (const auto& e : data.episodes)
    for (std::int64_t t = 0; t < e.length; ++t)
      rows[e.first + t].copy_((base + (e.first + t)).clamp_max(e.first + e.length - 1));
  return rows;
}

}  // namespace gp::policy
