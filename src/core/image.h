#pragma once
// Images and points shared by every module.
//
// Pixel layout: 8-bit RGB, interleaved (HWC), rows top to bottom, `stride` bytes per row
// (>= 3 * width). Coordinates are continuous pixel coordinates of the stored image: (0,0) is
// the top-left corner of the top-left pixel, x to the right, y down; the centre of pixel
// (column c, row r) is (c + 0.5, r + 0.5). Changing resolution is a scale by the size ratio.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace gp {

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
};

// Non-owning view of an RGB8 image. Not thread-safe for concurrent writes to one pixel.
struct ImageView {
  std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;  // bytes between the starts of consecutive rows

  std::uint8_t* pixel(int x, int y) const { return data + y * stride + 3 * static_cast<std::ptrdiff_t>(x); }
};

struct ConstImageView {
  const std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;

  ConstImageView() = default;
  ConstImageView(const std::uint8_t* d, int w, int h, std::ptrdiff_t s)
      : data(d), width(w), height(h), stride(s) {}
  ConstImageView(const ImageView& v)
      : data(v.data), width(v.width), height(v.height), stride(v.stride) {}  // NOLINT
  const std::uint8_t* pixel(int x, int y) const {
    return data + y * stride + 3 * static_cast<std::ptrdiff_t>(x);
  }
};

// Owning, tightly packed RGB8 image (stride = 3 * width).
struct ImageRGB8 {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> data;  // [height, width, 3]

  ImageRGB8() = default;
  ImageRGB8(int w, int h) : width(w), height(h), data(static_cast<std::size_t>(w) * h * 3, 0) {}

  ImageView view() { return {data.data(), width, height, 3 * static_cast<std::ptrdiff_t>(width)}; }
  ConstImageView view() const { return {data.data(), width, height, 3 * static_cast<std::ptrdiff_t>(width)}; }
};

}  // namespace gp
