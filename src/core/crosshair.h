#pragma once
// The gaze-prompt crosshair (paper `app:crosshair`): a cross with a small centre ring, cyan
// RGB (0,255,255), fixed opacity, the same geometry for every task, cue source and instruction.
//
// Geometry is given as fractions of the image WIDTH, so one style draws the same picture at any
// resolution: the paper's half-arm is 120 px in the 2160-px head crop, about 12.4 px at 224.
// Shapes (centre c, width W, all in continuous pixel coordinates, core/image.h convention):
//   horizontal arm  [c.x - a, c.x + a] x [c.y - t/2, c.y + t/2]     a = half_arm * W
//   vertical arm    [c.x - t/2, c.x + t/2] x [c.y - a, c.y + a]     t = arm_thickness * W
//   centre ring     {p : r_out - ring_thickness*W <= |p - c| <= r_out}, r_out = ring_radius * W
// The crosshair is the union of the three. Each pixel is blended as
//   out = in * (1 - opacity * coverage) + colour * opacity * coverage,
// where coverage in [0,1] is the area fraction of the pixel square inside the union: exact in x
// (interval lengths), and in y exact for the straight edges and midpoint-sampled (16 samples per
// pixel row) near the ring. Because coverage is an area, drawing at 224 directly agrees with
// drawing at 2160 and area-downsampling to 224 (tests/core/test_crosshair.cpp states the error).
//
// Cost: only the pixels in the crosshair's bounding box (about 25x25 at 224, 241x241 at 2160)
// are read or written, independent of image size. Thread-safety: pure functions; concurrent
// calls must not draw into overlapping pixels of one image.

#include <array>
#include <cstdint>

#include "core/image.h"

namespace gp {

struct CrosshairStyle {
  double half_arm = 120.0 / 2160.0;        // paper: 120 px at 2160 (12.44 px at 224)
  double arm_thickness = 20.0 / 2160.0;    // 2.07 px at 224: survives resizing, thin at 2160
  double ring_radius = 40.0 / 2160.0;      // outer radius of the centre ring, 4.15 px at 224
  double ring_thickness = 14.0 / 2160.0;   // 1.45 px at 224
  std::array<std::uint8_t, 3> color = {0, 255, 255};  // cyan, paper
  double opacity = 0.85;                   // fixed alpha in [0,1]
};

// Inclusive-exclusive pixel rectangle [x0, x1) x [y0, y1); empty when x0 >= x1 or y0 >= y1.
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x0 >= x1 || y0 >= y1; }
};

// True when `center` is finite and inside the image: 0 <= x < width, 0 <= y < height.
bool crosshair_center_valid(int width, int height, Vec2 center);

// The pixels draw_crosshair may touch for this centre on a width x height image (clipped to the
// image; empty when the centre is invalid).
PixelRect crosshair_bbox(int width, int height, Vec2 center, const CrosshairStyle& style = {});

// Draws the crosshair centred at `center` (pixel coordinates of `image`), clipped at the
// borders. Returns false and leaves the image untouched when the centre is NaN/inf or outside
// the image. Throws gp::UserError for a style with negative sizes or opacity outside [0,1].
bool draw_crosshair(ImageView image, Vec2 center, const CrosshairStyle& style = {});

}  // namespace gp
