#pragma once
// A small anti-aliased software rasteriser for the synthetic scenes.
//
// Shapes are given in continuous pixel coordinates of the target image (core/image.h
// convention: pixel (c, r) covers [c, c+1) x [r, r+1), centre (c+0.5, r+0.5)). Coverage of a
// pixel is estimated from the signed distance d of its centre to the shape's boundary
// (negative inside): coverage = clamp(0.5 - d + grow, 0, 1). `grow` (pixels) widens a shape,
// used to close the seams between adjacent mesh quads. Colours are blended as
// dst += (colour - dst) * coverage * alpha. Only pixels inside the image are touched.
// Everything is deterministic (no threads, no platform-dependent rounding beyond IEEE double).

#include <cstdint>
#include <vector>

#include "core/image.h"

namespace gp::sim {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};

class Canvas {
 public:
  explicit Canvas(ImageView target) : img_(target) {}
  ImageView view() const { return img_; }

  void fill(Rgb colour);
  void circle(Vec2 centre, double radius, Rgb colour, double alpha = 1.0);
  // Annulus between radius - half_width and radius + half_width.
  void ring(Vec2 centre, double radius, double half_width, Rgb colour, double alpha = 1.0);
  // Segment with rounded ends ("stadium"), e.g. an arm link.
  void capsule(Vec2 a, Vec2 b, double radius, Rgb colour, double alpha = 1.0);
  // Convex polygon, either winding. Non-convex input is filled as if convex (max of edge distances).
  void convex_polygon(const std::vector<Vec2>& pts, Rgb colour, double alpha = 1.0, double grow = 0.0);

 private:
  template <class DistanceFn>
  void shade(double x0, double y0, double x1, double y1, Rgb colour, double alpha, double grow,
             const DistanceFn& distance);
  ImageView img_;
};

Rgb mix(Rgb a, Rgb b, double t);  // a*(1-t) + b*t
Rgb scale(Rgb a, double f);       // clamped

}  // namespace gp::sim
