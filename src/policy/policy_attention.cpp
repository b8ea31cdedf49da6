#include "policy/policy_attention.h"

#include <algorithm>
#include <map>

#include "core/error.h"
#include "policy/policy_data.h"

namespace gp::policy {

nlohmann::json to_json(const GazeAttention& a) {
  return {{"frames", a.frames},
          {"overlap", a.overlap},
          {"overlap_chance", a.overlap_chance},
          {"near_mass", a.near_mass},
          {"near_chance", a.near_chance}};
}

namespace {

// One CHW uint8 image tensor [3, H, W] as HWC bytes.
std::vector<std::uint8_t> hwc_bytes(const torch::Tensor& chw) {
  const auto t = chw.permute({1, 2, 0}).contiguous();
  return {t.data_ptr<std::uint8_t>(), t.data_ptr<std::uint8_t>() + t.numel()};
}

}  // namespace

std::vector<std::vector<GazeAttention>> gaze_attention(const std::vector<PolicyRunner*>& runners,
                                                       const GazeAttentionOptions& o) {
  if (runners.empty()) throw UserError("policy attention: no policy");
  if (o.frame_stride < 1)
    throw UserError("--frame-stride must be >= 1, got " + std::to_string(o.frame_stride));
  if (o.max_frames_per_task < 1)
    throw UserError("--max-frames must be >= 1, got " + std::to_string(o.max_frames_per_task));
  const int g = runners.front()->grid();
  for (const PolicyRunner* runner : runners)
    if (runner->grid() != g)
      throw UserError("policy attention: the policies' head grids differ (" + std::to_string(g) + " and " +
                      std::to_string(runner->grid()) + ")");
  LoadOptions lo;
  lo.tasks = o.tasks;
  lo.gaze_grid = g;
  lo.frame_stride = o.frame_stride;
  const PolicyData data = load_policy_data(o.dataset, lo);
  if (data.episodes.empty()) throw UserError(o.dataset.string() + ": no episode of the selected tasks");
  const auto rows = data.image_row.accessor<std::int64_t, 1>();
  const auto target = data.gaze_target.accessor<float, 2>();
  const auto state = data.state.accessor<float, 2>();
  const int cells = g * g;
  const int hw = static_cast<int>(data.head.size(3)), hh = static_cast<int>(data.head.size(2));
  const int ww = static_cast<int>(data.left.size(3)), wh = static_cast<int>(data.left.size(2));

  // Per runner, per task in first-seen order.
  std::vector<std::map<std::string, GazeAttention>> by_task(runners.size());
  std::vector<std::string> order;
  for (const auto& ep : data.episodes) {
    if (!by_task.front().count(ep.task)) {
      order.push_back(ep.task);
      for (auto& m : by_task) m[ep.task].task = ep.task;
    }
    const int before = by_task.front()[ep.task].frames;
    int scored = 0;
    for (std::int64_t f = ep.first; f < ep.first + ep.length && before + scored < o.max_frames_per_task;
         ++f) {
      const std::int64_t row = rows[f];
      if (row < 0) continue;
      int peak = 0;
      float total = 0.0f;
      for (int c = 0; c < cells; ++c) {
        total += target[f][c];
        if (target[f][c] > target[f][peak]) peak = c;
      }
      if (total <= 0.0f) continue;  // no tracker sample on this frame
      const auto head = hwc_bytes(data.head[row]);
      const auto left = hwc_bytes(data.left[row]);
      const auto right = hwc_bytes(data.right[row]);
      PolicyInput in;
      in.head = ConstImageView(head.data(), hw, hh, 3 * static_cast<std::ptrdiff_t>(hw));
      in.left = ConstImageView(left.data(), ww, wh, 3 * static_cast<std::ptrdiff_t>(ww));
      in.right = ConstImageView(right.data(), ww, wh, 3 * static_cast<std::ptrdiff_t>(ww));
      for (int k = 0; k < 14; ++k) in.state[static_cast<std::size_t>(k)] = state[f][k];
      in.instruction =
          data.instructions[static_cast<std::size_t>(data.frame_instruction[static_cast<std::size_t>(f)])];
      const int py = peak / g, px = peak % g;
      for (std::size_t i = 0; i < runners.size(); ++i) {
        runners[i]->act(in);
        const std::vector<float> a = runners[i]->last_attention();
        if (static_cast<int>(a.size()) != cells)
          throw UserError("policy attention: the map has " + std::to_string(a.size()) + " cells, expected " +
                          std::to_string(cells));
        double overlap = 0.0, near = 0.0;
        for (int c = 0; c < cells; ++c)
          overlap += static_cast<double>(a[static_cast<std::size_t>(c)]) * target[f][c] / total;
        int block = 0;
        for (int y = std::max(0, py - 1); y <= std::min(g - 1, py + 1); ++y)
          for (int x = std::max(0, px - 1); x <= std::min(g - 1, px + 1); ++x) {
            near += a[static_cast<std::size_t>(y * g + x)];
            ++block;
          }
        GazeAttention& r = by_task[i][ep.task];
        r.overlap += overlap;
        r.near_mass += near;
        r.near_chance += static_cast<double>(block) / cells;
      }
      ++scored;
    }
    for (auto& m : by_task) m[ep.task].frames += scored;
  }
  std::vector<std::vector<GazeAttention>> out(runners.size());
  for (std::size_t i = 0; i < runners.size(); ++i)
    for (const auto& t : order) {
      GazeAttention r = by_task[i][t];
      if (r.frames > 0) {
        r.overlap /= r.frames;
        r.near_mass /= r.frames;
        r.near_chance /= r.frames;
      }
      r.overlap_chance = 1.0 / cells;
      out[i].push_back(r);
    }
  return out;
}

std::vector<GazeAttention> gaze_attention(PolicyRunner& runner, const GazeAttentionOptions& o) {
  return gaze_attention(std::vector<PolicyRunner*>{&runner}, o).front();
}

}  // namespace gp::policy
