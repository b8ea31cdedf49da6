#include "train/sample_images.h"

#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "core/error.h"

namespace gp::train {
namespace {

void write_png(const std::filesystem::path& path, const std::uint8_t* data, int width, int height, int channels) {
  const auto tmp = path.string() + ".tmp-" + std::to_string(::getpid());
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw UserError(path.string() + ": cannot write");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    std::filesystem::remove(tmp);
    throw UserError(path.string() + ": PNG encoding failed");
  }
  png_init_io(png, f);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8,
               channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < height; ++y)
    png_write_row(png, const_cast<png_bytep>(data + static_cast<std::size_t>(y) * width * channels));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  std::fclose(f);
  std::filesystem::rename(tmp, path);
}

}  // namespace

void write_sample_png(const std::filesystem::path& path, const ImageRGB8& image) {
  write_png(path, image.data.data(), image.width, image.height, 3);
}

void write_heatmap_png(const std::filesystem::path& path, std::span<const float> probs, int size) {
  GP_CHECK(probs.size() == static_cast<std::size_t>(size) * size, "heatmap size");
  const float mx = std::max(1e-30f, *std::max_element(probs.begin(), probs.end()));
  std::vector<std::uint8_t> g(probs.size());
  for (std::size_t i = 0; i < probs.size(); ++i)
    g[i] = static_cast<std::uint8_t>(std::clamp(probs[i] / mx * 255.0f + 0.5f, 0.0f, 255.0f));
  write_png(path, g.data(), size, size, 1);
}

}  // namespace gp::train
