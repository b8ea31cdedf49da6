#include "core/geometry.h"

#include <cmath>
#include <numbers>
#include <sstream>

#include "core/error.h"

namespace gp {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

[[noreturn]] void bad_field(const std::string& source, const std::string& field, const std::string& what) {
  throw UserError(source + ": field '" + field + "' " + what);
}

std::string num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// Panorama frame (x right, y up, -z forward) <-> camera frame before rotation (x right,
// y down, z forward): a 180-degree turn about x, its own inverse.
Vec3 flip_yz(Vec3 v) { return {v.x, -v.y, -v.z}; }

}  // namespace

double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
double norm(Vec3 a) { return std::sqrt(dot(a, a)); }
Vec3 normalized(Vec3 a) {
  const double n = norm(a);
  GP_CHECK(n > 0.0, "normalized() of a zero vector");
  return (1.0 / n) * a;
}

Vec3 mul(const Mat3& m, Vec3 v) {
  return {m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
          m[6] * v.x + m[7] * v.y + m[8] * v.z};
}

Vec3 mul_transposed(const Mat3& m, Vec3 v) {
  return {m[0] * v.x + m[3] * v.y + m[6] * v.z, m[1] * v.x + m[4] * v.y + m[7] * v.z,
          m[2] * v.x + m[5] * v.y + m[8] * v.z};
}

// ---------------------------------------------------------------------------------- fisheye

double FisheyeModel::radius(double theta) const {
  if (kind == FisheyeKind::kEquidistant) return theta;
  const double t2 = theta * theta;
  return theta * (1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))));
}

double FisheyeModel::radius_derivative(double theta) const {
  if (kind == FisheyeKind::kEquidistant) return 1.0;
  const double t2 = theta * theta;
  return 1.0 + t2 * (3.0 * k[0] + t2 * (5.0 * k[1] + t2 * (7.0 * k[2] + t2 * 9.0 * k[3])));
}

std::optional<double> FisheyeModel::theta_from_radius(double r) const {
  if (r < 0.0) return std::nullopt;
  if (kind == FisheyeKind::kEquidistant) {
    if (r > max_theta) return std::nullopt;
    return r;
  }
  const double r_max = radius(max_theta);
  if (r > r_max * (1.0 + 1e-12)) return std::nullopt;
  // Newton's method safeguarded by bisection on [0, max_theta], where r(theta) increases.
  double lo = 0.0;
  double hi = max_theta;
  double theta = std::min(r, max_theta);
  for (int i = 0; i < 100; ++i) {
    const double f = radius(theta) - r;
    if (std::abs(f) < 1e-13) break;
    if (f > 0.0) {
      hi = theta;
    } else {
      lo = theta;
    }
    const double step = f / radius_derivative(theta);
    double next = theta - step;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (next == theta) break;
    theta = next;
  }
  return theta;
}

std::optional<Vec2> FisheyeModel::project(Vec3 ray) const {
  const double rho = std::hypot(ray.x, ray.y);
  if (rho == 0.0 && ray.z == 0.0) return std::nullopt;
  const double theta = std::atan2(rho, ray.z);
  if (theta > max_theta) return std::nullopt;
  if (rho == 0.0) return Vec2{cx, cy};
  const double r = radius(theta);
  return Vec2{fx * r * ray.x / rho + cx, fy * r * ray.y / rho + cy};
}

std::optional<Vec3> FisheyeModel::unproject(Vec2 pixel) const {
  const double nx = (pixel.x - cx) / fx;
  const double ny = (pixel.y - cy) / fy;
  const double r = std::hypot(nx, ny);
  if (r == 0.0) return Vec3{0.0, 0.0, 1.0};
  const auto theta = theta_from_radius(r);
  if (!theta) return std::nullopt;
  const double s = std::sin(*theta) / r;
  return Vec3{s * nx, s * ny, std::cos(*theta)};
}

// ------------------------------------------------------------------------------ calibration

void Calibration::validate(const std::string& source) const {
  if (!(sphere_radius > 0.0) || !std::isfinite(sphere_radius))
    bad_field(source, "sphere.radius", "must be a positive number, got " + num(sphere_radius));
  if (pano_width <= 0)
    bad_field(source, "panorama.width", "must be positive, got " + std::to_string(pano_width));
  if (pano_height <= 0)
    bad_field(source, "panorama.height", "must be positive, got " + std::to_string(pano_height));
  if (!(pano_fov_h_deg > 0.0 && pano_fov_h_deg <= 360.0))
    bad_field(source, "panorama.fov_deg[0]", "must be in (0, 360], got " + num(pano_fov_h_deg));
  if (!(pano_fov_v_deg > 0.0 && pano_fov_v_deg <= 180.0))
    bad_field(source, "panorama.fov_deg[1]", "must be in (0, 180], got " + num(pano_fov_v_deg));
  const Mat3& m = camera_from_panorama;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const double d = m[3 * i] * m[3 * j] + m[3 * i + 1] * m[3 * j + 1] + m[3 * i + 2] * m[3 * j + 2];
      if (std::abs(d - (i == j ? 1.0 : 0.0)) > 1e-6)
        bad_field(source, "camera_from_panorama", "must be a rotation matrix (rows orthonormal to 1e-6)");
    }
  }
  const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
                     m[2] * (m[3] * m[7] - m[4] * m[6]);
  if (det < 0.0) bad_field(source, "camera_from_panorama", "must have determinant +1, got " + num(det));
  if (!(fisheye.fx > 0.0) || !(fisheye.fy > 0.0))
    bad_field(source, "fisheye.fx/fy", "must be positive, got " + num(fisheye.fx) + ", " + num(fisheye.fy));
  if (!(fisheye.max_theta > 0.0 && fisheye.max_theta <= std::numbers::pi))
    bad_field(source, "fisheye.max_theta_deg",
              "must be in (0, 180], got " + num(fisheye.max_theta / kDegToRad));
  if (fisheye.kind == FisheyeKind::kKannalaBrandt) {
    constexpr int kSamples = 2000;
    for (int i = 0; i <= kSamples; ++i) {
      const double theta = fisheye.max_theta * i / kSamples;
      if (!(fisheye.radius_derivative(theta) > 0.0))
        bad_field(source, "fisheye.k",
                  "makes r(theta) non-increasing at theta = " + num(theta / kDegToRad) +
                      " deg; lower max_theta_deg or fix k1..k4");
    }
  }
  if (raw_width <= 0 || raw_height <= 0)
    bad_field(source, "raw.width/height",
              "must be positive, got " + std::to_string(raw_width) + "x" + std::to_string(raw_height));
  if (!(crop_width > 0.0) || !(crop_height > 0.0) || crop_x < 0.0 || crop_y < 0.0 ||
      crop_x + crop_width > raw_width || crop_y + crop_height > raw_height)
    bad_field(source, "crop",
              "must be a non-empty rectangle inside the " + std::to_string(raw_width) + "x" +
                  std::to_string(raw_height) + " raw frame, got [" + num(crop_x) + ", " + num(crop_y) + ", " +
                  num(crop_width) + ", " + num(crop_height) + "]");
  if (view_width <= 0 || view_height <= 0)
    bad_field(source, "view.width/height",
              "must be positive, got " + std::to_string(view_width) + "x" + std::to_string(view_height));
}

const char* to_string(RegistrationStatus status) {
  switch (status) {
    case RegistrationStatus::kOk:
      return "ok";
    case RegistrationStatus::kNoSphereHit:
      return "no_sphere_hit";
    case RegistrationStatus::kOutsidePanorama:
      return "outside_panorama";
    case RegistrationStatus::kOutsideLens:
      return "outside_lens";
    case RegistrationStatus::kOutsideView:
      return "outside_view";
  }
  return "unknown";
}

// ----------------------------------------------------------------------------------- pieces

std::optional<Vec3> intersect_sphere(const GazeRay& ray, Vec3 centre, double radius) {
  const double len = norm(ray.direction);
  if (!(len > 0.0) || !std::isfinite(len)) return std::nullopt;
  const Vec3 d = (1.0 / len) * ray.direction;
  const Vec3 m = ray.origin - centre;
  const double b = dot(m, d);
  const double c = dot(m, m) - radius * radius;
  const double disc = b * b - c;
  if (disc < 0.0) return std::nullopt;
  const double t = -b + std::sqrt(disc);
  if (!(t > 0.0)) return std::nullopt;
  return ray.origin + t * d;
}

Vec2 direction_to_lonlat(Vec3 dir) {
  return {std::atan2(dir.x, -dir.z), std::atan2(dir.y, std::hypot(dir.x, dir.z))};
}

Vec3 lonlat_to_direction(Vec2 lonlat) {
  const double cl = std::cos(lonlat.y);
  return {cl * std::sin(lonlat.x), std::sin(lonlat.y), -cl * std::cos(lonlat.x)};
}

Vec2 lonlat_to_pano(const Calibration& c, Vec2 lonlat) {
  return {(lonlat.x / (c.pano_fov_h_deg * kDegToRad) + 0.5) * c.pano_width,
          (0.5 - lonlat.y / (c.pano_fov_v_deg * kDegToRad)) * c.pano_height};
}

Vec2 pano_to_lonlat(const Calibration& c, Vec2 p) {
  return {(p.x / c.pano_width - 0.5) * c.pano_fov_h_deg * kDegToRad,
          (0.5 - p.y / c.pano_height) * c.pano_fov_v_deg * kDegToRad};
}

bool pano_contains(const Calibration& c, Vec2 p) {
  return p.x >= 0.0 && p.x <= c.pano_width && p.y >= 0.0 && p.y <= c.pano_height;
}

std::optional<Vec2> pano_to_raw(const Calibration& c, Vec2 pano_pixel) {
  const Vec3 dir = lonlat_to_direction(pano_to_lonlat(c, pano_pixel));
  return c.fisheye.project(mul(c.camera_from_panorama, flip_yz(dir)));
}

std::optional<Vec2> raw_to_pano(const Calibration& c, Vec2 raw_pixel) {
  const auto ray = c.fisheye.unproject(raw_pixel);
  if (!ray) return std::nullopt;
  return lonlat_to_pano(c, direction_to_lonlat(flip_yz(mul_transposed(c.camera_from_panorama, *ray))));
}

Vec2 raw_to_view(const Calibration& c, Vec2 raw) {
  return {(raw.x - c.crop_x) * c.view_width / c.crop_width,
          (raw.y - c.crop_y) * c.view_height / c.crop_height};
}

Vec2 view_to_raw(const Calibration& c, Vec2 view) {
  return {view.x * c.crop_width / c.view_width + c.crop_x, view.y * c.crop_height / c.view_height + c.crop_y};
}

bool view_contains(const Calibration& c, Vec2 v) {
  return v.x >= 0.0 && v.x <= c.view_width && v.y >= 0.0 && v.y <= c.view_height;
}

// ----------------------------------------------------------------------------------- chains

Registration register_gaze(const Calibration& c, const GazeRay& ray) {
  const auto hit = intersect_sphere(ray, c.sphere_centre, c.sphere_radius);
  if (!hit) return {RegistrationStatus::kNoSphereHit, std::nullopt};
  const Vec3 from_centre = *hit - c.sphere_centre;
  if (!(norm(from_centre) > 0.0)) return {RegistrationStatus::kNoSphereHit, std::nullopt};
  const Vec2 pano = lonlat_to_pano(c, direction_to_lonlat(normalized(from_centre)));
  if (!pano_contains(c, pano)) return {RegistrationStatus::kOutsidePanorama, std::nullopt};
  const auto raw = pano_to_raw(c, pano);
  if (!raw) return {RegistrationStatus::kOutsideLens, std::nullopt};
  const Vec2 view = raw_to_view(c, *raw);
  return {view_contains(c, view) ? RegistrationStatus::kOk : RegistrationStatus::kOutsideView, view};
}

std::optional<GazeRay> view_to_gaze_ray(const Calibration& c, Vec2 view_pixel, Vec3 eye) {
  if (!(norm(eye - c.sphere_centre) < c.sphere_radius)) return std::nullopt;
  const auto pano = raw_to_pano(c, view_to_raw(c, view_pixel));
  if (!pano || !pano_contains(c, *pano)) return std::nullopt;
  const Vec3 on_sphere = c.sphere_centre + c.sphere_radius * lonlat_to_direction(pano_to_lonlat(c, *pano));
  const Vec3 d = on_sphere - eye;
  if (!(norm(d) > 0.0)) return std::nullopt;
  return GazeRay{eye, normalized(d)};
}

}  // namespace gp
