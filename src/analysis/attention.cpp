#include "analysis/attention.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "analysis/npy.h"
#include "analysis/report.h"
#include "core/error.h"
#include "core/files.h"
#include "io/png.h"

namespace gp::analysis {
namespace fs = std::filesystem;
namespace {

AttentionMap map_from(const std::string& name, std::int64_t h, std::int64_t w, const float* v) {
  AttentionMap m;
  m.name = name;
  m.height = static_cast<int>(h);
  m.width = static_cast<int>(w);
  m.values.assign(v, v + h * w);
  return m;
}

std::vector<AttentionMap> maps_from_file(const fs::path& file, bool single_name) {
  const NpyArray a = read_npy(file);
  std::vector<AttentionMap> out;
  if (a.shape.size() == 2) {
    out.push_back(
        map_from(single_name ? file.stem().string() : "frame_0", a.shape[0], a.shape[1], a.values.data()));
  } else if (a.shape.size() == 3) {
    if (!single_name && a.shape[0] > 0) {
      for (std::int64_t i = 0; i < a.shape[0]; ++i) {
        out.push_back(map_from("frame_" + std::to_string(i), a.shape[1], a.shape[2],
                               a.values.data() + i * a.shape[1] * a.shape[2]));
      }
    } else {
      throw UserError(file.string() + ": a per-frame map must have shape [H, W], got 3 dimensions");
    }
  } else {
    throw UserError(file.string() + ": expected shape [H, W] or [N, H, W], got " +
                    std::to_string(a.shape.size()) + " dimensions");
  }
  for (const auto& m : out) {
    if (m.height == 0 || m.width == 0) throw UserError(file.string() + ": empty map");
  }
  return out;
}

std::array<double, 3> viridis(double t) {
  static const double k[5][3] = {{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  t = std::clamp(t, 0.0, 1.0) * 4.0;
  const int i = std::min(3, static_cast<int>(t));
  const double f = t - i;
  return {k[i][0] + f * (k[i + 1][0] - k[i][0]), k[i][1] + f * (k[i + 1][1] - k[i][1]),
          k[i][2] + f * (k[i + 1][2] - k[i][2])};
}

std::string png_bytes(const ImageRGB8& image) {
  const std::vector<std::uint8_t> b = io::encode_png(image.view());
  return {b.begin(), b.end()};
}

}  // namespace

std::vector<AttentionMap> load_attention_maps(const fs::path& path) {
  if (fs::is_directory(path)) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(path)) {
      if (e.is_regular_file() && e.path().extension() == ".npy") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) throw UserError(path.string() + ": no .npy attention maps in the directory");
    std::vector<AttentionMap> out;
    for (const auto& f : files) {
      auto m = maps_from_file(f, true);
      out.push_back(std::move(m.front()));
    }
    return out;
  }
  if (!fs::exists(path)) throw UserError(path.string() + ": no such file or directory");
  return maps_from_file(path, false);
}

AttentionComparison compare_attention(const std::vector<AttentionMap>& a, const std::vector<AttentionMap>& b,
                                      stats::LogBase base) {
  std::map<std::string, const AttentionMap*> by_name;
  for (const auto& m : b) by_name[m.name] = &m;
  AttentionComparison c;
  c.base = base;
  for (const auto& ma : a) {
    auto it = by_name.find(ma.name);
    if (it == by_name.end())
      throw UserError("attention map '" + ma.name + "' of condition A has no counterpart in B");
    const AttentionMap& mb = *it->second;
    if (ma.height != mb.height || ma.width != mb.width) {
      throw UserError("attention map '" + ma.name + "': shapes differ (" + std::to_string(ma.height) + "x" +
                      std::to_string(ma.width) + " vs " + std::to_string(mb.height) + "x" +
                      std::to_string(mb.width) + ")");
    }
    try {
      c.frames.push_back({ma.name, stats::js_divergence(std::span<const float>(ma.values),
                                                        std::span<const float>(mb.values), base)});
    } catch (const UserError& e) {
      throw UserError("attention map '" + ma.name + "': " + e.what());
    }
  }
  if (a.size() != b.size()) {
    throw UserError("conditions differ in frame count (A " + std::to_string(a.size()) + ", B " +
                    std::to_string(b.size()) + ")");
  }
  double sum = 0.0;
  for (const auto& f : c.frames) sum += f.jsd;
  c.mean_jsd = c.frames.empty() ? 0.0 : sum / static_cast<double>(c.frames.size());
  return c;
}

ImageRGB8 render_heatmap(const AttentionMap& m, int size) {
  ImageRGB8 im(size, size);
  float vmax = 0.0f;
  for (float v : m.values) vmax = std::max(vmax, v);
  if (!(vmax > 0.0f)) vmax = 1.0f;
  for (int y = 0; y < size; ++y) {
    // Sample at the pixel centre in map-cell coordinates (cell centres at i + 0.5).
    const double fy = std::clamp((y + 0.5) * m.height / size - 0.5, 0.0, m.height - 1.0);
    const int y0 = static_cast<int>(fy), y1 = std::min(y0 + 1, m.height - 1);
    const double wy = fy - y0;
    for (int x = 0; x < size; ++x) {
      const double fx = std::clamp((x + 0.5) * m.width / size - 0.5, 0.0, m.width - 1.0);
      const int x0 = static_cast<int>(fx), x1 = std::min(x0 + 1, m.width - 1);
      const double wx = fx - x0;
      auto at = [&](int yy, int xx) { return static_cast<double>(m.values[yy * m.width + xx]); };
      const double v = (1 - wy) * ((1 - wx) * at(y0, x0) + wx * at(y0, x1)) +
                       wy * ((1 - wx) * at(y1, x0) + wx * at(y1, x1));
      const auto c = viridis(v / vmax);
      for (int k = 0; k < 3; ++k)
        im.data[3 * (y * size + x) + k] = static_cast<std::uint8_t>(std::lround(c[k]));
    }
  }
  return im;
}

std::vector<fs::path> write_attention_outputs(const fs::path& out_dir, const std::vector<AttentionMap>& a,
                                              const std::vector<AttentionMap>& b,
                                              const AttentionComparison& comparison,
                                              const fs::path& frames_dir) {
  fs::create_directories(out_dir);
  std::map<std::string, const AttentionMap*> by_name;
  for (const auto& m : b) by_name[m.name] = &m;
  std::vector<fs::path> written;
  constexpr int kPanel = 224, kGap = 4;
  nlohmann::json j;
  j["base"] = comparison.base == stats::LogBase::kTwo ? "2" : "e";
  j["mean_jsd"] = comparison.mean_jsd;
  j["frames"] = nlohmann::json::array();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const AttentionMap& ma = a[i];
    const AttentionMap& mb = *by_name.at(ma.name);
    const ImageRGB8 ha = render_heatmap(ma, kPanel), hb = render_heatmap(mb, kPanel);
    ImageRGB8 pair(2 * kPanel + kGap, kPanel);
    std::fill(pair.data.begin(), pair.data.end(), 255);
    for (int y = 0; y < kPanel; ++y) {
      std::copy_n(&ha.data[3 * y * kPanel], 3 * kPanel, &pair.data[3 * y * pair.width]);
      std::copy_n(&hb.data[3 * y * kPanel], 3 * kPanel, &pair.data[3 * (y * pair.width + kPanel + kGap)]);
    }
    const fs::path png = out_dir / (ma.name + ".png");
    io::write_png(png.string(), pair.view());
    written.push_back(png);
    // Overlay: the frame (if any) under each map at 55% opacity, as an SVG with data URIs.
    const fs::path frame = frames_dir.empty() ? fs::path() : frames_dir / (ma.name + ".png");
    std::string frame_uri;
    if (!frame.empty() && fs::exists(frame)) {
      const std::string bytes = read_text_file(frame);
      png_size(bytes, frame.string());  // rejects a non-PNG file by name
      frame_uri = "data:image/png;base64," + base64_encode(bytes);
    }
    std::ostringstream svg;
    svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << 2 * kPanel + kGap << "\" height=\""
        << kPanel + 22 << "\" font-family=\"sans-serif\" font-size=\"12\">";
    const ImageRGB8* maps[2] = {&ha, &hb};
    for (int k = 0; k < 2; ++k) {
      const int x = k * (kPanel + kGap);
      svg << "<rect x=\"" << x << "\" y=\"0\" width=\"" << kPanel << "\" height=\"" << kPanel
          << "\" fill=\"#333\"/>";
      if (!frame_uri.empty()) {
        svg << "<image x=\"" << x << "\" y=\"0\" width=\"" << kPanel << "\" height=\"" << kPanel
            << "\" preserveAspectRatio=\"none\" href=\"" << frame_uri << "\"/>";
      }
      svg << "<image x=\"" << x << "\" y=\"0\" width=\"" << kPanel << "\" height=\"" << kPanel
          << "\" opacity=\"" << (frame_uri.empty() ? 1.0 : 0.55) << "\" href=\"data:image/png;base64,"
          << base64_encode(png_bytes(*maps[k])) << "\"/><text x=\"" << x + 4 << "\" y=\"" << kPanel + 16
          << "\">" << (k ? "B" : "A") << "</text>";
    }
    char jsd[64];
    std::snprintf(jsd, sizeof jsd, "JSD %.4f", comparison.frames[i].jsd);
    svg << "<text x=\"" << 2 * kPanel + kGap << "\" y=\"" << kPanel + 16 << "\" text-anchor=\"end\">" << jsd
        << "</text></svg>\n";
    const fs::path svg_path = out_dir / (ma.name + ".svg");
    write_text_atomic(svg_path, svg.str());
    written.push_back(svg_path);
    j["frames"].push_back({{"name", ma.name},
                           {"jsd", comparison.frames[i].jsd},
                           {"image", png.filename().string()},
                           {"overlay", svg_path.filename().string()}});
  }
  const fs::path json_path = out_dir / "attention.json";
  write_text_atomic(json_path, j.dump(2) + "\n");
  written.push_back(json_path);
  return written;
}

}  // namespace gp::analysis
