#include "sim/objects.h"

#include <cmath>

#include "core/error.h"
#include "sim/robot.h"

namespace gp::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
double dist_xy(Vec3 a, Vec3 b) { return std::hypot(a.x - b.x, a.y - b.y); }
}  // namespace

void draw_object(const ObjectShape& b, Vec3 base, double yaw, std::vector<Prim>& out) {
  const Vec3 top = base + Vec3{0.0, 0.0, b.height};
  const double layer = top.z;
  if (b.kind == "bowl") {
    out.push_back(make_circle(top, b.size, b.colour, layer));
    out.push_back(make_circle(top, 0.78 * b.size, scale(b.colour, 0.70), layer + 1e-5));
    out.push_back(make_circle(base + Vec3{0, 0, 0.01}, 0.40 * b.size, scale(b.colour, 0.85), layer + 2e-5));
  } else if (b.kind == "cube") {
    out.push_back(make_box(top, b.size, b.size, yaw, scale(b.colour, 0.78), layer));
    out.push_back(make_box(top, 0.78 * b.size, 0.78 * b.size, yaw, b.colour, layer + 1e-5));
  } else if (b.kind == "plate") {
    out.push_back(make_circle(top, b.size, b.colour, layer));
    out.push_back(make_ring(top, 0.68 * b.size, 0.05 * b.size, scale(b.colour, 0.86), layer + 1e-5));
  } else if (b.kind == "cup") {
    const Vec3 handle = top + Vec3{std::cos(yaw) * 1.25 * b.size, std::sin(yaw) * 1.25 * b.size, 0};
    out.push_back(make_capsule(top, handle, 0.28 * b.size, b.colour, layer));
    out.push_back(make_circle(top, b.size, b.colour, layer + 1e-5));
    out.push_back(make_circle(top, 0.75 * b.size, scale(b.colour, 0.55), layer + 2e-5));
  } else if (b.kind == "trash") {
    std::vector<Vec3> pts;
    const double c = std::cos(yaw), s = std::sin(yaw);
    for (const Vec3& o : b.outline) pts.push_back(top + Vec3{c * o.x - s * o.y, s * o.x + c * o.y, 0});
    out.push_back(make_polygon(pts, b.colour, layer));
    std::vector<Vec3> inner;
    for (const Vec3& q : pts) inner.push_back(lerp(top, q, 0.45));
    out.push_back(make_polygon(inner, scale(b.colour, 0.8), layer + 1e-5));
  } else if (b.kind == "roll") {
    out.push_back(make_circle(top, b.size, b.colour, layer));
    out.push_back(make_ring(top, 0.62 * b.size, 0.06 * b.size, scale(b.colour, 0.88), layer + 1e-5));
    out.push_back(make_circle(top, 0.40 * b.size, Rgb{165, 125, 85}, layer + 2e-5));
    out.push_back(make_circle(top, 0.30 * b.size, Rgb{70, 60, 50}, layer + 3e-5));
  } else if (b.kind == "ball") {
    out.push_back(make_circle(base + Vec3{0, 0, b.size}, b.size, b.colour, layer));
  } else {
    GP_CHECK(false, "unknown object kind");
  }
}

Fixture make_fixture(const std::string& name, const std::string& kind, Vec3 centre) {
  Fixture f;
  f.name = name;
  f.kind = kind;
  f.centre = centre;
  return f;
}

void draw_fixture(const Fixture& f, std::vector<Prim>& out) {
  if (f.kind == "ring") {
    out.push_back(make_ring(f.centre, f.radius, 0.007, f.rim, 1e-4));
  } else if (f.kind == "tray") {
    out.push_back(make_box(f.centre, f.hx, f.hy, 0.0, f.rim, 1e-4));
    out.push_back(make_box(f.centre + Vec3{0, 0, 0.002}, f.hx - 0.014, f.hy - 0.014, 0.0, f.floor, 2e-4));
  } else if (f.kind == "spindle") {
    out.push_back(make_box(f.centre + Vec3{0, 0, 0.012}, 0.045, 0.045, 0.0, {60, 60, 66}, 0.012));
    out.push_back(make_circle(f.centre + Vec3{0, 0, 0.13}, 0.014, {30, 30, 34}, 0.13));  // black post
  } else if (f.kind == "ramp") {
    std::vector<Vec3> ramp = {{-0.36, 0.44, 0}, {0.36, 0.44, 0}, {0.40, 0.62, 0}, {-0.40, 0.62, 0}};
    out.push_back(make_polygon(ramp, {120, 128, 146}, 5e-5));
  } else {
    GP_CHECK(false, "unknown fixture kind");
  }
}

void Towel::lay_out() {
  stages.clear();
  Vec3 c = c0;
  double cw = w, ch = h;
  int layers = 1;
  const bool stage_fold[4] = {true, false, true, true};
  for (int k = 0; k < 4; ++k) {
    TowelStage st;
    st.fold = stage_fold[k];
    st.fold_y = c.y;
    st.centre = c;
    st.angle = kPi / 2;
    st.zmax = (layers - 1) * kLayer;
    if (st.fold) {
      st.grasp[kRightArm] = {c.x + cw / 2, c.y + ch / 2, 0};
      st.grasp[kLeftArm] = {c.x - cw / 2, c.y + ch / 2, 0};
      st.dest[kRightArm] = {c.x + cw / 2, c.y - ch / 2, 0};
      st.dest[kLeftArm] = {c.x - cw / 2, c.y - ch / 2, 0};
    } else {
      st.grasp[kRightArm] = {c.x + cw / 2, c.y, 0};
      st.grasp[kLeftArm] = {c.x - cw / 2, c.y, 0};
      st.dest[kRightArm] = {c.x, c.y + cw / 2, 0};
      st.dest[kLeftArm] = {c.x, c.y - cw / 2, 0};
    }
    // The node each arm takes: the one nearest its grasp point once the earlier stages are done
    // (the highest layer first).
    const std::vector<double> done(k, 1.0);
    for (int a = 0; a < 2; ++a) {
      double best = 1e30;
      for (int iu = 0; iu <= kN; ++iu)
        for (int iv = 0; iv <= kN; ++iv) {
          const Vec3 q = point(iu, iv, done);
          const double d = dist_xy(st.grasp[a], q) - 1e-3 * q.z;
          if (d < best) {
            best = d;
            st.node[a] = {iu, iv};
          }
        }
    }
    stages.push_back(st);
    if (st.fold) {
      c.y -= ch / 4;
      ch /= 2;
      layers *= 2;
    } else {
      std::swap(cw, ch);
    }
  }
}

Vec3 Towel::point(int iu, int iv, const std::vector<double>& progress) const {
  Vec3 p{c0.x + (iu / double(kN) - 0.5) * w, c0.y + (iv / double(kN) - 0.5) * h, 0.0};
  for (std::size_t k = 0; k < stages.size() && k < progress.size(); ++k) {
    const TowelStage& s = stages[k];
    const double e = progress[k];
    if (e <= 0.0) break;
    if (s.fold) {
      const double d = p.y - s.fold_y;
      if (d > 1e-9) {
        const double z = p.z;
        p.y = s.fold_y + d * std::cos(kPi * e);
        p.z = z + e * (2 * s.zmax + kLayer - 2 * z) + d * std::sin(kPi * e);
      }
    } else {
      const double a = s.angle * e, c = std::cos(a), sn = std::sin(a);
      const double dx = p.x - s.centre.x, dy = p.y - s.centre.y;
      p.x = s.centre.x + c * dx - sn * dy;
      p.y = s.centre.y + sn * dx + c * dy;
    }
  }
  return p;
}

void Towel::draw(const std::vector<double>& progress, std::vector<Prim>& out) const {
  std::array<std::array<Vec3, kN + 1>, kN + 1> g;
  for (int iu = 0; iu <= kN; ++iu)
    for (int iv = 0; iv <= kN; ++iv) g[iu][iv] = point(iu, iv, progress);
  const Rgb front{70, 130, 200}, back{150, 185, 228}, stripe_front{35, 70, 140}, stripe_back{110, 140, 190};
  for (int iu = 0; iu < kN; ++iu)
    for (int iv = 0; iv < kN; ++iv) {
      std::vector<Vec3> q = {g[iu][iv], g[iu + 1][iv], g[iu + 1][iv + 1], g[iu][iv + 1]};
      double area2 = 0.0, z = 0.0;
      for (int k = 0; k < 4; ++k) {
        area2 += q[k].x * q[(k + 1) % 4].y - q[(k + 1) % 4].x * q[k].y;
        z += 0.25 * q[k].z;
      }
      const bool up = area2 > 0.0;
      const bool stripe = iv == 0;
      const Rgb c = stripe ? (up ? stripe_front : stripe_back) : (up ? front : back);
      out.push_back(make_polygon(std::move(q), c, 1e-3 + z, 0.5));
    }
}

}  // namespace gp::sim
