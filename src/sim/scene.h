#pragma once
// World-space scene primitives and the cameras that project them.
//
// World frame (metres): origin on the table top, x to the robot's right, y forward (away from
// the robot), z up; the table top is z = 0. The head camera looks straight down from above the
// table (a pinhole, so objects on the table keep their shapes and raised parts look larger);
// wrist cameras look down from just above each gripper and turn with its yaw.
//
// A primitive is projected by mapping its points through the camera and its radii by the
// camera's local scale (pixels per metre at the primitive's anchor point), then drawn with
// the rasteriser. Primitives are painted in ascending `layer`, then in insertion order.

#include <vector>

#include "core/image.h"
#include "sim/raster.h"

namespace gp::sim {

struct Vec3 {
  double x = 0.0, y = 0.0, z = 0.0;
};
inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline Vec3 lerp(Vec3 a, Vec3 b, double t) { return a + t * (b - a); }

struct Prim {
  enum class Kind { kCircle, kRing, kCapsule, kPolygon };
  Kind kind = Kind::kCircle;
  Rgb colour;
  double alpha = 1.0;
  double layer = 0.0;
  int owner_arm = -1;  // 0 right, 1 left: skipped by that arm's own wrist camera
  Vec3 a, b;           // circle/ring centre = a; capsule from a to b
  double radius = 0.0;      // metres
  double half_width = 0.0;  // ring, metres
  double grow_px = 0.0;     // polygon widening in pixels (mesh seams)
  std::vector<Vec3> pts;    // polygon (convex)
};

Prim make_circle(Vec3 c, double r, Rgb colour, double layer, double alpha = 1.0);
Prim make_ring(Vec3 c, double r, double half_width, Rgb colour, double layer);
Prim make_capsule(Vec3 a, Vec3 b, double r, Rgb colour, double layer, int owner_arm = -1);
Prim make_polygon(std::vector<Vec3> pts, Rgb colour, double layer, double grow_px = 0.0);
// Axis-aligned-in-its-frame box footprint: centre c, half sizes, yaw (rad, CCW seen from above).
Prim make_box(Vec3 c, double half_x, double half_y, double yaw, Rgb colour, double layer);

class Camera {
 public:
  virtual ~Camera() = default;
  virtual int width() const = 0;
  virtual int height() const = 0;
  // Pixel position of a world point; false when the point is behind the camera.
  virtual bool project(Vec3 p, Vec2& out) const = 0;
  // Pixels per metre for a small horizontal length at p.
  virtual double scale_at(Vec3 p) const = 0;
  // Arm whose own primitives are not drawn (wrist cameras), or -1.
  virtual int skip_arm() const { return -1; }
};

// Pinhole looking straight down from height kHeadHeight above (0, kHeadCentreY); the table
// area |x| <= kHeadHalfWidth (at z = 0) spans the image width.
class HeadCamera : public Camera {
 public:
  static constexpr double kHeadHeight = 1.6;
  static constexpr double kHeadCentreY = 0.15;
  static constexpr double kHeadHalfWidth = 0.45;
  explicit HeadCamera(int size) : size_(size), f_(0.5 * size * kHeadHeight / kHeadHalfWidth) {}
  int width() const override { return size_; }
  int height() const override { return size_; }
  bool project(Vec3 p, Vec2& out) const override;
  double scale_at(Vec3 p) const override;

 private:
  int size_;
  double f_;
};

// Pinhole 0.12 m above a gripper tip, looking down, image "up" along the gripper's yaw.
class WristCamera : public Camera {
 public:
  WristCamera(int width, int height, Vec3 tip, double yaw, int arm);
  int width() const override { return w_; }
  int height() const override { return h_; }
  bool project(Vec3 p, Vec2& out) const override;
  double scale_at(Vec3 p) const override;
  int skip_arm() const override { return arm_; }

 private:
  int w_, h_;
  Vec3 eye_;
  double cos_, sin_, f_;
  int arm_;
};

// Paints `prims` (after `background`) into `out` as seen by `camera`; out must be camera-sized.
void render_view(const std::vector<Prim>& prims, const Camera& camera, Rgb background, ImageView out);

}  // namespace gp::sim
