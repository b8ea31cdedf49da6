#pragma once
// Image resampling used by registration and raw-recording synthesis (internal to gp_prompt).
// Pixel convention: core/image.h. Thread-safe (pure functions on distinct outputs).

#include "core/geometry.h"
#include "core/image.h"

namespace gp::prompt {

// Area (box-filter) resampling of the source rectangle [x, x + w) x [y, y + h) (continuous
// pixel coordinates, inside the image) to out_w x out_h: each output pixel is the
// coverage-weighted mean of the source pixels under its footprint. Exact copy when the
// rectangle is integral and the size unchanged.
void resample_area(ConstImageView src, double x, double y, double w, double h, int out_w, int out_h,
                   ImageRGB8& out);

// Bilinear sample at continuous position p (clamped to the image).
void sample_bilinear(ConstImageView src, Vec2 p, std::uint8_t rgb[3]);

// Renders the raw side-by-side fisheye frame (calibration raw size) whose left-crop view is
// `view` (calibration view size): inside the crop every raw pixel samples the view at
// raw_to_view(pixel centre); the right half repeats the left half; the rest is black.
void render_raw_from_view(const Calibration& c, ConstImageView view, ImageRGB8& raw);

// The left-crop square view of a raw frame (area resampling of the crop to the view size).
void crop_view_from_raw(const Calibration& c, ConstImageView raw, ImageRGB8& view);

}  // namespace gp::prompt
