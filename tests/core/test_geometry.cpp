#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/error.h"
#include "core/geometry.h"

namespace gp {
namespace {

constexpr double kPi = std::numbers::pi;

// VR180 panorama, one 2160-px fisheye eye whose 90-degree ray lands on the eye's edge, left
// eye cropped and scaled to 224.
Calibration paper_like(FisheyeKind kind) {
  Calibration c;
  c.fisheye.kind = kind;
  c.fisheye.fx = c.fisheye.fy = 1080.0 / (kPi / 2.0);
  c.fisheye.cx = c.fisheye.cy = 1080.0;
  if (kind == FisheyeKind::kKannalaBrandt) c.fisheye.k = {0.02, -0.005, 0.001, -0.0002};
  c.view_width = c.view_height = 224;
  return c;
}

Mat3 rotation_y(double deg) {
  const double a = deg * kPi / 180.0;
  return {std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a)};
}

Mat3 rotation_x(double deg) {
  const double a = deg * kPi / 180.0;
  return {1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a)};
}

Mat3 matmul(const Mat3& a, const Mat3& b) {
  Mat3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r[3 * i + j] += a[3 * i + k] * b[3 * k + j];
  return r;
}

void expect_view(const Calibration& c, const GazeRay& ray, double x, double y, double tol = 1e-9) {
  const Registration reg = register_gaze(c, ray);
  ASSERT_EQ(reg.status, RegistrationStatus::kOk) << to_string(reg.status);
  ASSERT_TRUE(reg.view);
  EXPECT_NEAR(reg.view->x, x, tol);
  EXPECT_NEAR(reg.view->y, y, tol);
}

TEST(Geometry, HandComputedEquidistant) {
  const Calibration c = paper_like(FisheyeKind::kEquidistant);
  const double s = std::sqrt(0.5);
  // Straight ahead: panorama centre, optical axis, view centre.
  expect_view(c, {{0, 0, 0}, {0, 0, -1}}, 112.0, 112.0);
  // 45 deg right: pano u = 0.75 * 2160 = 1620; fisheye r = f * pi/4 = 540 px right of 1080.
  EXPECT_NEAR(lonlat_to_pano(c, direction_to_lonlat({s, 0, -s})).x, 1620.0, 1e-9);
  expect_view(c, {{0, 0, 0}, {s, 0, -s}}, 1620.0 * 224 / 2160, 112.0);
  // 30 deg up: pano v = (0.5 - 1/6) * 2160 = 720; raw y = 1080 - 360 = 720.
  expect_view(c, {{0, 0, 0}, {0, 0.5, -std::sqrt(0.75)}}, 112.0, 720.0 * 224 / 2160);
  // The eye 32 mm right of the sphere centre, looking at the sphere point straight ahead.
  expect_view(c, {{0.032, 0, 0}, {-0.032, 0, -10}}, 112.0, 112.0);
  // ... and the same eye looking straight ahead hits the sphere at lon = asin(0.032/10) right.
  const double lon = std::asin(0.032 / 10.0);
  expect_view(c, {{0.032, 0, 0}, {0, 0, -1}}, (1080.0 + c.fisheye.fx * lon) * 224 / 2160, 112.0);
}

TEST(Geometry, HandComputedKannalaBrandt) {
  const Calibration c = paper_like(FisheyeKind::kKannalaBrandt);
  const double s = std::sqrt(0.5);
  // theta = pi/4: r = theta (1 + k1 t^2 + k2 t^4 + k3 t^6 + k4 t^8) = 0.7937549896490608.
  EXPECT_NEAR(c.fisheye.radius(kPi / 4), 0.7937549896490608, 1e-15);
  expect_view(c, {{0, 0, 0}, {s, 0, -s}}, 168.5958535325139, 112.0, 1e-9);
}

TEST(Geometry, SphereIntersectionFromOffsetEye) {
  const auto hit = intersect_sphere({{0, 0, 3}, {0, 0, -1}}, {0, 0, 0}, 5.0);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->z, -5.0, 1e-12);
  // Outside the sphere looking away: no forward hit.
  EXPECT_FALSE(intersect_sphere({{0, 0, 8}, {0, 0, 1}}, {0, 0, 0}, 5.0));
  EXPECT_FALSE(intersect_sphere({{0, 0, 0}, {0, 0, 0}}, {0, 0, 0}, 5.0));
}

TEST(Geometry, KannalaBrandtNewtonInversion) {
  const Calibration c = paper_like(FisheyeKind::kKannalaBrandt);
  for (int i = 0; i <= 1000; ++i) {
    const double theta = c.fisheye.max_theta * i / 1000.0;
    const auto back = c.fisheye.theta_from_radius(c.fisheye.radius(theta));
    ASSERT_TRUE(back);
    EXPECT_NEAR(*back, theta, 1e-12) << i;
  }
  EXPECT_FALSE(c.fisheye.theta_from_radius(c.fisheye.radius(c.fisheye.max_theta) * 1.01));
}

// The two chains are exact inverses: view pixel -> gaze ray -> view pixel over a grid, for
// both models, with an eye offset, a rotated camera and a non-square, offset crop.
void round_trip_grid(const Calibration& c, Vec3 eye) {
  int checked = 0;
  double worst = 0.0;
  for (int iy = 0; iy <= 60; ++iy) {
    for (int ix = 0; ix <= 60; ++ix) {
      const Vec2 q{c.view_width * (ix + 0.25) / 61.0, c.view_height * (iy + 0.25) / 61.0};
      const auto ray = view_to_gaze_ray(c, q, eye);
      if (!ray) continue;
      const Registration reg = register_gaze(c, *ray);
      ASSERT_TRUE(reg.view) << to_string(reg.status);
      worst = std::max(worst, std::hypot(reg.view->x - q.x, reg.view->y - q.y));
      ++checked;
    }
  }
  EXPECT_GT(checked, 61 * 61 / 2);  // most of the view lies inside the lens and panorama
  EXPECT_LT(worst, 1e-6);
}

TEST(Geometry, RoundTripEquidistant) {
  round_trip_grid(paper_like(FisheyeKind::kEquidistant), {0.03, -0.01, 0.02});
}

TEST(Geometry, RoundTripKannalaBrandtRotatedOffsetCrop) {
  Calibration c = paper_like(FisheyeKind::kKannalaBrandt);
  c.camera_from_panorama = matmul(rotation_y(8.0), rotation_x(-5.0));
  c.sphere_centre = {0.0, 0.05, 0.01};
  c.sphere_radius = 3.0;
  c.crop_x = 100;
  c.crop_y = 60;
  c.crop_width = 1900;
  c.crop_height = 2000;
  c.view_width = 190;
  c.view_height = 200;
  c.validate();
  round_trip_grid(c, {-0.032, 0.0, 0.0});
}

TEST(Geometry, RaysRoundTripThroughTheView) {
  // Ray -> pixel -> ray: the registered pixel's gaze ray points at the same sphere point.
  const Calibration c = paper_like(FisheyeKind::kKannalaBrandt);
  const Vec3 eye{0.02, 0.01, 0.0};
  for (double lon = -60; lon <= 60; lon += 7.5) {
    for (double lat = -60; lat <= 60; lat += 7.5) {
      const Vec3 target = c.sphere_radius * lonlat_to_direction({lon * kPi / 180, lat * kPi / 180});
      const GazeRay ray{eye, target - eye};
      const Registration reg = register_gaze(c, ray);
      ASSERT_EQ(reg.status, RegistrationStatus::kOk);
      const auto back = view_to_gaze_ray(c, *reg.view, eye);
      ASSERT_TRUE(back);
      EXPECT_NEAR(dot(normalized(back->direction), normalized(ray.direction)), 1.0, 1e-12);
    }
  }
}

TEST(Geometry, FailureStatuses) {
  Calibration c = paper_like(FisheyeKind::kEquidistant);
  EXPECT_EQ(register_gaze(c, {{0, 0, 0}, {0, 0, 1}}).status, RegistrationStatus::kOutsidePanorama);
  EXPECT_EQ(register_gaze(c, {{0, 0, 20}, {0, 0, 1}}).status, RegistrationStatus::kNoSphereHit);
  // Narrow lens: 60 deg to the side is beyond max_theta.
  c.fisheye.max_theta = 50.0 * kPi / 180.0;
  EXPECT_EQ(register_gaze(c, {{0, 0, 0}, {std::sin(1.05), 0, -std::cos(1.05)}}).status,
            RegistrationStatus::kOutsideLens);
  // Crop the left quarter only: a gaze to the right is outside the view but still reported.
  c = paper_like(FisheyeKind::kEquidistant);
  c.crop_width = c.crop_height = 540;
  const Registration reg = register_gaze(c, {{0, 0, 0}, {0, 0, -1}});
  EXPECT_EQ(reg.status, RegistrationStatus::kOutsideView);
  ASSERT_TRUE(reg.view);
  EXPECT_NEAR(reg.view->x, 1080.0 * 224 / 540, 1e-9);
}

TEST(Geometry, ValidateNamesTheField) {
  Calibration c = paper_like(FisheyeKind::kKannalaBrandt);
  c.crop_width = 5000;
  try {
    c.validate("calib.json");
    FAIL() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("calib.json: field 'crop'"), std::string::npos) << e.what();
  }
  c = paper_like(FisheyeKind::kKannalaBrandt);
  c.fisheye.k = {-0.5, 0, 0, 0};  // r(theta) turns over below 95 deg
  EXPECT_THROW(c.validate(), UserError);
  c = paper_like(FisheyeKind::kEquidistant);
  c.camera_from_panorama = {1, 0, 0, 0, 1, 0, 0, 0, 2};
  EXPECT_THROW(c.validate(), UserError);
  c = paper_like(FisheyeKind::kEquidistant);
  c.camera_from_panorama = {1, 0, 0, 0, 1, 0, 0, 0, -1};  // a reflection
  EXPECT_THROW(c.validate(), UserError);
  EXPECT_NO_THROW(paper_like(FisheyeKind::kKannalaBrandt).validate());
}

}  // namespace
}  // namespace gp
