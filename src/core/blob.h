#pragma once
// Colour-blob detector (paper `app:cue_baselines`, the current-position cue and the Kalman
// cue's measurement): the centroid of the largest connected region whose pixels fall in an
// HSV range.
//
// HSV here: V = max(R,G,B)/255, S = (max - min)/max (0 for black), H in degrees [0, 360) with
// red at 0, yellow at 60 (the usual hexcone). The test is exact (no division: comparisons of
// cross-multiplied integers), and a hue range with h_min > h_max wraps through 0 degrees.
//
// The defaults select a saturated orange ping-pong ball: hue 8..35 degrees, S >= 0.55,
// V >= 0.35. The recommended ball colour for rendering is RGB (255, 115, 20) (hue 23.5 deg,
// S 0.92, V 1.0), which stays inside the range under shading down to V 0.35. Greys, whites,
// skin-like low-saturation tones, yellow (60 deg) and red (0 deg) are outside it.
//
// One pass over the image: per row a branch-free mask, run extraction, and union-find over
// runs of consecutive rows (8- or 4-connectivity). Cost is linear in pixels; a BlobDetector
// keeps its buffers between frames. Not thread-safe per object; detect_blob is.

#include <cstdint>
#include <optional>
#include <vector>

#include "core/image.h"

namespace gp {

struct BlobConfig {
  double h_min_deg = 8.0;
  double h_max_deg = 35.0;
  double s_min = 0.55;
  double s_max = 1.0;
  double v_min = 0.35;
  double v_max = 1.0;
  int min_area = 4;        // pixels; a largest blob smaller than this counts as no detection
  int connectivity = 8;    // 8 or 4
};

struct Blob {
  Vec2 centroid;           // mean of the member pixels' centres, pixel coordinates
  int area = 0;            // pixels
  int x0 = 0, y0 = 0;      // bounding box [x0, x1) x [y0, y1), pixels
  int x1 = 0, y1 = 0;
};

// The ball colour the defaults are tuned for (see above).
inline constexpr std::uint8_t kDefaultBallRgb[3] = {255, 115, 20};

// True when (r, g, b) is inside the config's HSV range (the detector's own test).
bool in_hsv_range(std::uint8_t r, std::uint8_t g, std::uint8_t b, const BlobConfig& config);

class BlobDetector {
 public:
  // Throws gp::UserError for an invalid config (ranges outside [0,1] / [0,360], connectivity
  // not 4 or 8, min_area < 1).
  explicit BlobDetector(BlobConfig config = {});
  // The largest blob (ties: the first in raster order of its top-left run), or nullopt.
  std::optional<Blob> detect(ConstImageView image);
  const BlobConfig& config() const { return config_; }

 private:
  BlobConfig config_;
  struct Run {
    int row, start, end;  // pixels [start, end) of one row
    int parent;           // union-find link (index into runs_); roots are the earliest run
  };
  struct Stats {
    long long area;
    double sum_x, sum_y;
    int x0, y0, x1, y1;
  };
  std::vector<std::uint8_t> mask_;
  std::vector<Run> runs_;
  std::vector<Stats> stats_;
};

std::optional<Blob> detect_blob(ConstImageView image, const BlobConfig& config = {});

}  // namespace gp
