#include "sim/scene.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace gp::sim {

Prim make_circle(Vec3 c, double r, Rgb colour, double layer, double alpha) {
  Prim p;
  p.kind = Prim::Kind::kCircle;
  p.a = c;
  p.radius = r;
  p.colour = colour;
  p.layer = layer;
  p.alpha = alpha;
  return p;
}

Prim make_ring(Vec3 c, double r, double half_width, Rgb colour, double layer) {
  Prim p;
  p.kind = Prim::Kind::kRing;
  p.a = c;
  p.radius = r;
  p.half_width = half_width;
  p.colour = colour;
  p.layer = layer;
  return p;
}

Prim make_capsule(Vec3 a, Vec3 b, double r, Rgb colour, double layer, int owner_arm) {
  Prim p;
  p.kind = Prim::Kind::kCapsule;
  p.a = a;
  p.b = b;
  p.radius = r;
  p.colour = colour;
  p.layer = layer;
  p.owner_arm = owner_arm;
  return p;
}

Prim make_polygon(std::vector<Vec3> pts, Rgb colour, double layer, double grow_px) {
  Prim p;
  p.kind = Prim::Kind::kPolygon;
  p.pts = std::move(pts);
  p.colour = colour;
  p.layer = layer;
  p.grow_px = grow_px;
  if (!p.pts.empty()) p.a = p.pts[0];
  return p;
}

Prim make_box(Vec3 c, double half_x, double half_y, double yaw, Rgb colour, double layer) {
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  std::vector<Vec3> pts;
  const double sx[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
  for (int i = 0; i < 4; ++i) {
    const double lx = sx[i] * half_x, ly = sv[i] * half_y;
    pts.push_back({c.x + cy * lx - sy * ly, c.y + sy * lx + cy * ly, c.z});
  }
  return make_polygon(std::move(pts), colour, layer);
}

bool HeadCamera::project(Vec3 p, Vec2& out) const {
  const double depth = kHeadHeight - p.z;
  if (depth <= 0.05) return false;
  out.x = 0.5 * size_ + f_ * p.x / depth;
  out.y = 0.5 * size_ - f_ * (p.y - kHeadCentreY) / depth;
  return true;
}

double HeadCamera::scale_at(Vec3 p) const { return f_ / std::max(0.05, kHeadHeight - p.z); }

WristCamera::WristCamera(int width, int height, Vec3 tip, double yaw, int arm)
    : w_(width), h_(height), eye_(tip + Vec3{0.0, 0.0, 0.12}), cos_(std::cos(yaw)), sin_(std::sin(yaw)),
      f_(0.5 * width / std::tan(0.5 * 1.5)), arm_(arm) {}

bool WristCamera::project(Vec3 p, Vec2& out) const {
  const double depth = eye_.z - p.z;
  if (depth <= 0.02) return false;
  const double dx = p.x - eye_.x, dy = p.y - eye_.y;
  // Gripper frame: forward = (cos yaw', sin yaw') with yaw' = yaw + 90 deg (yaw 0 faces +y).
  const double fwd = -sin_ * dx + cos_ * dy;
  const double side = cos_ * dx + sin_ * dy;
  out.x = 0.5 * w_ + f_ * side / depth;
  out.y = 0.62 * h_ - f_ * fwd / depth;
  return true;
}

double WristCamera::scale_at(Vec3 p) const { return f_ / std::max(0.02, eye_.z - p.z); }

void render_view(const std::vector<Prim>& prims, const Camera& camera, Rgb background, ImageView out) {
  Canvas canvas(out);
  canvas.fill(background);
  std::vector<std::size_t> order(prims.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return prims[a].layer < prims[b].layer; });
  const int skip = camera.skip_arm();
  std::vector<Vec2> pts;
  for (std::size_t idx : order) {
    const Prim& p = prims[idx];
    if (skip >= 0 && p.owner_arm == skip) continue;
    Vec2 a, b;
    switch (p.kind) {
      case Prim::Kind::kCircle:
        if (camera.project(p.a, a)) canvas.circle(a, p.radius * camera.scale_at(p.a), p.colour, p.alpha);
        break;
      case Prim::Kind::kRing:
        if (camera.project(p.a, a)) {
          const double s = camera.scale_at(p.a);
          canvas.ring(a, p.radius * s, p.half_width * s, p.colour, p.alpha);
        }
        break;
      case Prim::Kind::kCapsule:
        if (camera.project(p.a, a) && camera.project(p.b, b)) {
          const double s = 0.5 * (camera.scale_at(p.a) + camera.scale_at(p.b));
          canvas.capsule(a, b, p.radius * s, p.colour, p.alpha);
        }
        break;
      case Prim::Kind::kPolygon: {
        pts.clear();
        bool ok = true;
        for (const Vec3& q : p.pts) {
          Vec2 v;
          if (!camera.project(q, v)) {
            ok = false;
            break;
          }
          pts.push_back(v);
        }
        if (ok) canvas.convex_polygon(pts, p.colour, p.alpha, p.grow_px);
        break;
      }
    }
  }
}

}  // namespace gp::sim
