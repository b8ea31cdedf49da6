#include "model/preprocess.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "core/error.h"
#include "core/json_file.h"

namespace gp::model {
namespace {

constexpr int kPrecisionBits = 32 - 8 - 2;

double bicubic(double x) {
  constexpr double a = -0.5;
  x = std::fabs(x);
  if (x < 1.0) return ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0;
  if (x < 2.0) return (((x - 5.0) * x + 8.0) * x - 4.0) * a;
  return 0.0;
}

// Per output index: first input index, tap count, fixed-point weights (ksize per output).
struct Coeffs {
  int ksize = 0;
  std::vector<int> first, count;
  std::vector<std::int32_t> weights;
};

Coeffs precompute(int in_size, int out_size) {
  const double scale = static_cast<double>(in_size) / out_size;
  const double filterscale = std::max(scale, 1.0);
  const double support = 2.0 * filterscale;
  Coeffs c;
  c.ksize = static_cast<int>(std::ceil(support)) * 2 + 1;
  c.first.resize(out_size);
  c.count.resize(out_size);
  c.weights.assign(static_cast<std::size_t>(out_size) * c.ksize, 0);
  std::vector<double> k(c.ksize);
  for (int o = 0; o < out_size; ++o) {
    const double center = (o + 0.5) * scale;
    const double ss = 1.0 / filterscale;
    int xmin = static_cast<int>(center - support + 0.5);
    if (xmin < 0) xmin = 0;
    int xmax = static_cast<int>(center + support + 0.5);
    if (xmax > in_size) xmax = in_size;
    xmax -= xmin;
    double ww = 0.0;
    for (int x = 0; x < xmax; ++x) {
      k[x] = bicubic((x + xmin - center + 0.5) * ss);
      ww += k[x];
    }
    for (int x = 0; x < xmax; ++x) {
      const double w = ww != 0.0 ? k[x] / ww : k[x];
      const double f = w * (1 << kPrecisionBits);
      c.weights[static_cast<std::size_t>(o) * c.ksize + x] =
          static_cast<std::int32_t>(w < 0 ? -0.5 + f : 0.5 + f);
    }
    c.first[o] = xmin;
    c.count[o] = xmax;
  }
  return c;
}

std::uint8_t clip8(std::int64_t ss) {
  const std::int64_t v = ss >> kPrecisionBits;
  return static_cast<std::uint8_t>(std::clamp<std::int64_t>(v, 0, 255));
}

int get_int(const nlohmann::json& j, const char* key, int fallback, const std::string& what) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return fallback;
  if (!it->is_number_integer() || it->get<long long>() <= 0 || it->get<long long>() > 1 << 16) {
    throw UserError(what + ": field '" + key + "' must be a positive integer, got " + it->dump());
  }
  return it->get<int>();
}

bool get_bool(const nlohmann::json& j, const char* key, bool fallback, const std::string& what) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return fallback;
  if (!it->is_boolean()) throw UserError(what + ": field '" + key + "' must be a boolean");
  return it->get<bool>();
}

std::array<float, 3> get_triplet(const nlohmann::json& j, const char* key, std::array<float, 3> fallback,
                                 const std::string& what) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return fallback;
  if (!it->is_array() || it->size() != 3) throw UserError(what + ": field '" + key + "' must be 3 numbers");
  std::array<float, 3> out{};
  for (int i = 0; i < 3; ++i) {
    if (!(*it)[i].is_number()) throw UserError(what + ": field '" + key + "' must be 3 numbers");
    out[i] = (*it)[i].get<float>();
  }
  return out;
}

}  // namespace

ClipImageProcessorConfig clip_image_processor_for_size(int image_size) {
  ClipImageProcessorConfig c;
  c.shortest_edge = c.crop_height = c.crop_width = image_size;
  return c;
}

ClipImageProcessorConfig load_clip_image_processor_config(const std::filesystem::path& dir) {
  ClipImageProcessorConfig c;
  const auto path = dir / "preprocessor_config.json";
  if (!std::filesystem::exists(path)) return c;
  const std::string what = path.string();
  const nlohmann::json j = read_json_file(path);
  if (!j.is_object()) throw UserError(what + ": not a JSON object");
  c.do_resize = get_bool(j, "do_resize", c.do_resize, what);
  c.do_center_crop = get_bool(j, "do_center_crop", c.do_center_crop, what);
  c.do_rescale = get_bool(j, "do_rescale", c.do_rescale, what);
  c.do_normalize = get_bool(j, "do_normalize", c.do_normalize, what);
  if (auto it = j.find("size"); it != j.end() && !it->is_null()) {
    if (it->is_number_integer()) {
      c.shortest_edge = get_int(j, "size", c.shortest_edge, what);
    } else if (it->is_object() && it->contains("shortest_edge")) {
      c.shortest_edge = get_int(*it, "shortest_edge", c.shortest_edge, what + " size");
    } else {
      throw UserError(what + ": field 'size' must be an integer or {\"shortest_edge\": n}, got " +
                      it->dump());
    }
  }
  if (auto it = j.find("crop_size"); it != j.end() && !it->is_null()) {
    if (it->is_number_integer()) {
      c.crop_height = c.crop_width = get_int(j, "crop_size", c.crop_height, what);
    } else if (it->is_object()) {
      c.crop_height = get_int(*it, "height", c.crop_height, what + " crop_size");
      c.crop_width = get_int(*it, "width", c.crop_width, what + " crop_size");
    } else {
      throw UserError(what + ": field 'crop_size' must be an integer or {height, width}");
    }
  }
  if (auto it = j.find("resample"); it != j.end() && !(it->is_number_integer() && it->get<int>() == 3)) {
    throw UserError(what + ": only resample 3 (bicubic) is supported, got " + it->dump());
  }
  if (auto it = j.find("rescale_factor"); it != j.end() && !it->is_null()) {
    if (!it->is_number()) throw UserError(what + ": field 'rescale_factor' must be a number");
    c.rescale_factor = it->get<double>();
  }
  c.mean = get_triplet(j, "image_mean", c.mean, what);
  c.std = get_triplet(j, "image_std", c.std, what);
  for (float s : c.std) {
    if (!(s > 0)) throw UserError(what + ": image_std entries must be positive");
  }
  return c;
}

ImageRGB8 resize_bicubic_pil(ConstImageView image, int out_width, int out_height) {
  if (image.width < 1 || image.height < 1 || !image.data) throw UserError("resize: empty input image");
  if (out_width < 1 || out_height < 1) {
    throw UserError("resize: bad output size " + std::to_string(out_width) + "x" +
                    std::to_string(out_height));
  }
  // Horizontal pass (skipped when the width is unchanged), into a packed uint8 image.
  ImageRGB8 tmp;
  ConstImageView src = image;
  if (out_width != image.width) {
    const Coeffs cx = precompute(image.width, out_width);
    tmp = ImageRGB8(out_width, image.height);
    for (int y = 0; y < image.height; ++y) {
      const std::uint8_t* row = image.pixel(0, y);
      std::uint8_t* out = tmp.data.data() + static_cast<std::size_t>(y) * out_width * 3;
      for (int o = 0; o < out_width; ++o) {
        const std::int32_t* k = &cx.weights[static_cast<std::size_t>(o) * cx.ksize];
        std::int64_t s0 = 1 << (kPrecisionBits - 1), s1 = s0, s2 = s0;
        const std::uint8_t* p = row + 3 * static_cast<std::ptrdiff_t>(cx.first[o]);
        for (int x = 0; x < cx.count[o]; ++x, p += 3) {
          s0 += p[0] * static_cast<std::int64_t>(k[x]);
          s1 += p[1] * static_cast<std::int64_t>(k[x]);
          s2 += p[2] * static_cast<std::int64_t>(k[x]);
        }
        out[3 * o] = clip8(s0);
        out[3 * o + 1] = clip8(s1);
        out[3 * o + 2] = clip8(s2);
      }
    }
    src = tmp.view();
  }
  ImageRGB8 dst(out_width, out_height);
  if (out_height == src.height) {
    for (int y = 0; y < out_height; ++y) {
      std::copy_n(src.pixel(0, y), 3 * static_cast<std::size_t>(out_width),
                  dst.data.data() + 3 * static_cast<std::size_t>(y) * out_width);
    }
    return dst;
  }
  const Coeffs cy = precompute(src.height, out_height);
  for (int o = 0; o < out_height; ++o) {
    const std::int32_t* k = &cy.weights[static_cast<std::size_t>(o) * cy.ksize];
    std::uint8_t* out = dst.data.data() + static_cast<std::size_t>(o) * out_width * 3;
    for (int x = 0; x < 3 * out_width; ++x) {
      std::int64_t s = 1 << (kPrecisionBits - 1);
      for (int t = 0; t < cy.count[o]; ++t)
        s += src.pixel(0, cy.first[o] + t)[x] * static_cast<std::int64_t>(k[t]);
      out[x] = clip8(s);
    }
  }
  return dst;
}

std::vector<float> clip_preprocess(ConstImageView image, const ClipImageProcessorConfig& c) {
  if (image.width < 1 || image.height < 1 || !image.data)
    throw UserError("clip_preprocess: empty input image");
  ImageRGB8 resized;
  ConstImageView cur = image;
  if (c.do_resize) {
    const int w = image.width, h = image.height;
    const int short_side = std::min(w, h), long_side = std::max(w, h);
    const int new_long = static_cast<int>(
        static_cast<double>(static_cast<long long>(c.shortest_edge) * long_side) / short_side);
    const int out_w = w <= h ? c.shortest_edge : new_long;
    const int out_h = w <= h ? new_long : c.shortest_edge;
    if (out_w != w || out_h != h) {
      resized = resize_bicubic_pil(image, out_w, out_h);
      cur = resized.view();
    }
  }
  const int ch = c.do_center_crop ? c.crop_height : cur.height;
  const int cw = c.do_center_crop ? c.crop_width : cur.width;
  const int top = (cur.height - ch) >= 0 ? (cur.height - ch) / 2 : -((ch - cur.height + 1) / 2);
  const int left = (cur.width - cw) >= 0 ? (cur.width - cw) / 2 : -((cw - cur.width + 1) / 2);
  std::vector<float> out(static_cast<std::size_t>(3) * ch * cw);
  for (int cidx = 0; cidx < 3; ++cidx) {
    const float scale_mean = c.mean[cidx], scale_std = c.std[cidx];
    for (int y = 0; y < ch; ++y) {
      const int sy = y + top;
      for (int x = 0; x < cw; ++x) {
        const int sx = x + left;
        const bool inside = sy >= 0 && sy < cur.height && sx >= 0 && sx < cur.width;
        const double raw = inside ? cur.pixel(sx, sy)[cidx] : 0.0;
        float v = c.do_rescale ? static_cast<float>(raw * c.rescale_factor) : static_cast<float>(raw);
        if (c.do_normalize) v = (v - scale_mean) / scale_std;
        out[(static_cast<std::size_t>(cidx) * ch + y) * cw + x] = v;
      }
    }
  }
  return out;
}

}  // namespace gp::model
