#include "io/png.h"

#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/files.h"

namespace gp::io {
namespace {

// libpng reports errors through a callback that must not return; we longjmp back to the
// function that owns the png struct and turn the message into a UserError there.
struct ErrorState {
  std::jmp_buf jump;
  char message[256] = {0};
};

void on_error(png_structp png, png_const_charp msg) {
  auto* state = static_cast<ErrorState*>(png_get_error_ptr(png));
  std::snprintf(state->message, sizeof state->message, "%s", msg);
  std::longjmp(state->jump, 1);
}

void on_warning(png_structp, png_const_charp) {}

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

// The libpng calls that can longjmp live in these small functions, each with its own setjmp and
// no C++ objects created or changed after it, so the jump never skips a destructor.
struct Header {
  png_uint_32 width = 0, height = 0;
  int color_type = 0, bit_depth = 0, channels = 0, out_depth = 0;
};

bool read_header(png_structp png, png_infop info, std::FILE* file, ErrorState& state, Header* h) {
  if (setjmp(state.jump)) return false;
  png_init_io(png, file);
  png_set_sig_bytes(png, 8);
  png_read_info(png, info);
  h->width = png_get_image_width(png, info);
  h->height = png_get_image_height(png, info);
  h->color_type = png_get_color_type(png, info);
  h->bit_depth = png_get_bit_depth(png, info);
  if (h->color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (h->color_type == PNG_COLOR_TYPE_GRAY && h->bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (h->bit_depth == 16) png_set_strip_16(png);
  if (h->color_type == PNG_COLOR_TYPE_GRAY || h->color_type == PNG_COLOR_TYPE_GRAY_ALPHA)
    png_set_gray_to_rgb(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  png_set_strip_alpha(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  h->channels = png_get_channels(png, info);
  h->out_depth = png_get_bit_depth(png, info);
  return true;
}

bool read_pixels(png_structp png, png_bytep* rows, ErrorState& state) {
  if (setjmp(state.jump)) return false;
  png_read_image(png, rows);
  png_read_end(png, nullptr);
  return true;
}

void append_bytes(png_structp png, png_bytep data, png_size_t n) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + n);
}

void flush_nothing(png_structp) {}

bool write_pixels(png_structp png, png_infop info, std::vector<std::uint8_t>* out, int width, int height,
                  int colour_type, png_bytep* rows, ErrorState& state) {
  if (setjmp(state.jump)) return false;
  png_set_write_fn(png, out, append_bytes, flush_nothing);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8, colour_type,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, nullptr);
  return true;
}

std::vector<std::uint8_t> encode(const std::string& what, const std::uint8_t* data, int width, int height,
                                 std::ptrdiff_t stride, int channels) {
  if (data == nullptr || width <= 0 || height <= 0) {
    throw UserError(what + ": cannot write an empty image (" + std::to_string(width) + "x" +
                    std::to_string(height) + ")");
  }
  ErrorState state;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &state, on_error, on_warning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_write_struct(&png, nullptr);
    throw UserError(what + ": cannot create PNG writer");
  }
  std::vector<png_bytep> rows(static_cast<std::size_t>(height));
  for (int y = 0; y < height; ++y) rows[y] = const_cast<png_bytep>(data + y * stride);
  std::vector<std::uint8_t> out;
  const bool ok = write_pixels(png, info, &out, width, height,
                               channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY, rows.data(), state);
  png_destroy_write_struct(&png, &info);
  if (!ok) throw UserError(what + ": PNG encoding failed: " + state.message);
  return out;
}

}  // namespace

ImageRGB8 read_png(const std::string& path) {
  File file(std::fopen(path.c_str(), "rb"));
  if (!file) throw UserError(path + ": cannot open PNG for reading: " + std::strerror(errno));
  unsigned char sig[8];
  if (std::fread(sig, 1, 8, file.get()) != 8 || png_sig_cmp(sig, 0, 8) != 0) {
    throw UserError(path + ": not a PNG file (bad signature)");
  }
  ErrorState state;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &state, on_error, on_warning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    throw UserError(path + ": cannot create PNG reader");
  }
  Header h;
  if (!read_header(png, info, file.get(), state, &h)) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw UserError(path + ": corrupt PNG: " + state.message);
  }
  if (h.channels != 3 || h.out_depth != 8 || h.width == 0 || h.height == 0 || h.width > (1u << 16) ||
      h.height > (1u << 16)) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw UserError(path + ": unsupported PNG layout (" + std::to_string(h.width) + "x" +
                    std::to_string(h.height) + ", colour type " + std::to_string(h.color_type) + ", depth " +
                    std::to_string(h.bit_depth) + ")");
  }
  ImageRGB8 image(static_cast<int>(h.width), static_cast<int>(h.height));
  std::vector<png_bytep> rows(h.height);
  for (png_uint_32 y = 0; y < h.height; ++y)
    rows[y] = image.data.data() + static_cast<std::size_t>(y) * h.width * 3;
  const bool ok = read_pixels(png, rows.data(), state);
  png_destroy_read_struct(&png, &info, nullptr);
  if (!ok) throw UserError(path + ": corrupt PNG: " + state.message);
  return image;
}

std::vector<std::uint8_t> encode_png(ConstImageView image) {
  return encode("PNG image", image.data, image.width, image.height, image.stride, 3);
}

void write_png(const std::string& path, ConstImageView image) {
  write_file_atomic(path, encode(path, image.data, image.width, image.height, image.stride, 3));
}

void write_png_gray(const std::string& path, std::span<const std::uint8_t> pixels, int width, int height) {
  if (pixels.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(std::max(0, height)))
    throw UserError(path + ": grey image of " + std::to_string(pixels.size()) + " bytes is not " +
                    std::to_string(width) + "x" + std::to_string(height));
  write_file_atomic(path, encode(path, pixels.data(), width, height, width, 1));
}

}  // namespace gp::io
