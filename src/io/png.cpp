#include "io/png.h"

#include <png.h>
#include <unistd.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"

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

bool write_pixels(png_structp png, png_infop info, std::FILE* file, int width, int height, png_bytep* rows,
                  ErrorState& state) {
  if (setjmp(state.jump)) return false;
  png_init_io(png, file);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8,
               PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, nullptr);
  return true;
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

void write_png(const std::string& path, ConstImageView image) {
  if (image.data == nullptr || image.width <= 0 || image.height <= 0) {
    throw UserError(path + ": cannot write an empty image (" + std::to_string(image.width) + "x" +
                    std::to_string(image.height) + ")");
  }
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  File file(std::fopen(tmp.c_str(), "wb"));
  if (!file) throw UserError(path + ": cannot open for writing: " + std::strerror(errno));
  auto fail = [&](const std::string& why) {
    file.reset();
    std::remove(tmp.c_str());
    throw UserError(path + ": " + why);
  };
  ErrorState state;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &state, on_error, on_warning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_write_struct(&png, nullptr);
    fail("cannot create PNG writer");
  }
  std::vector<png_bytep> rows(static_cast<std::size_t>(image.height));
  for (int y = 0; y < image.height; ++y) rows[y] = const_cast<png_bytep>(image.pixel(0, y));
  const bool ok = write_pixels(png, info, file.get(), image.width, image.height, rows.data(), state);
  png_destroy_write_struct(&png, &info);
  if (!ok) fail(std::string("PNG write failed: ") + state.message);
  if (std::fflush(file.get()) != 0 || ::fsync(::fileno(file.get())) != 0)
    fail(std::string("write failed: ") + std::strerror(errno));
  if (std::fclose(file.release()) != 0) {
    std::remove(tmp.c_str());
    throw UserError(path + ": write failed: " + std::strerror(errno));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw UserError(path + ": cannot rename temporary file into place: " + ec.message());
  }
}

}  // namespace gp::io
