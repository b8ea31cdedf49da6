#pragma once
// Gaze registration geometry (paper `app:gaze_projection`): the display chain that shows the
// robot's head fisheye image to a VR operator, and its inverse that maps the operator's
// eye-tracker gaze ray back to a pixel of the head image the policy sees.
//
// Display (forward) chain, for a pixel q of the left-cropped square head view:
//   view pixel -> raw fisheye pixel (undo crop/scale) -> camera ray (fisheye unprojection,
//   Newton inversion for Kannala-Brandt) -> panorama direction (camera_from_panorama^T) ->
//   equirectangular (longitude, latitude) -> panorama pixel -> point on the viewing sphere ->
//   the gaze ray from the eye to that point.
// Registration (inverse) chain: headset-frame gaze ray -> intersection with the viewing sphere
//   -> equirectangular coordinates -> panorama-to-fisheye mapping -> raw fisheye pixel ->
//   pixel of the left-cropped square view.
//
// Frames and units.
//   Headset frame (OpenXR convention): +x right, +y up, -z forward; metres. The viewing sphere
//   (centre `sphere_centre`, radius `sphere_radius`) and gaze-ray origins (the eye, which may
//   be offset from the centre) are in it. The panorama frame is the headset frame's axes
//   centred at the sphere centre: longitude = atan2(x, -z) (positive to the right), latitude =
//   asin(y) (positive up), both radians.
//   Panorama pixels: equirectangular image of pano_width x pano_height covering longitude
//   [-fov_h/2, fov_h/2] left to right and latitude [fov_v/2, -fov_v/2] top to bottom (VR180:
//   180 x 180 degrees); u = (lon / fov_h + 0.5) * width, v = (0.5 - lat / fov_v) * height.
//   Camera frame (OpenCV convention): +x right, +y down, +z along the optical axis. A panorama
//   direction d maps to the camera as camera_from_panorama * diag(1, -1, -1) * d.
//   All pixel coordinates follow core/image.h: (0,0) is the top-left corner of the top-left
//   pixel, pixel centres at +0.5. Fisheye intrinsics (cx, cy) are in that convention too
//   (an OpenCV calibration's principal point is + 0.5 here).
//   Raw head image: the side-by-side stereo frame (raw_width x raw_height); the left eye is the
//   left half and the fisheye model describes it in raw-frame pixels. The square view is the
//   crop rectangle (crop_x, crop_y, crop_width, crop_height) of the raw frame scaled to
//   view_width x view_height: view = (raw - crop_origin) * view_size / crop_size.
//
// Fisheye models (theta = angle between the ray and the optical axis, radians):
//   equidistant:     r(theta) = theta
//   kannala_brandt:  r(theta) = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)
//   pixel = (fx r x / rho + cx, fy r y / rho + cy), rho = sqrt(x^2 + y^2); the optical axis maps
//   to (cx, cy). Unprojection solves r(theta) = |normalised offset| by Newton's method, valid
//   for theta in [0, max_theta] where r is increasing (checked by validate()).
//
// All functions are pure and thread-safe.

#include <array>
#include <optional>
#include <string>

#include "core/image.h"

namespace gp {

struct Vec3 {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};

inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
double dot(Vec3 a, Vec3 b);
double norm(Vec3 a);
Vec3 normalized(Vec3 a);  // a / |a|; a must be non-zero

// Row-major 3x3 rotation matrix.
using Mat3 = std::array<double, 9>;
constexpr Mat3 kIdentity3 = {1, 0, 0, 0, 1, 0, 0, 0, 1};
Vec3 mul(const Mat3& m, Vec3 v);
Vec3 mul_transposed(const Mat3& m, Vec3 v);  // m^T v

enum class FisheyeKind { kEquidistant, kKannalaBrandt };

struct FisheyeModel {
  FisheyeKind kind = FisheyeKind::kEquidistant;
  double fx = 1.0;  // pixels per radian of r(theta)
  double fy = 1.0;
  double cx = 0.0;  // principal point, raw-frame pixels (core/image.h convention)
  double cy = 0.0;
  std::array<double, 4> k = {0, 0, 0, 0};  // k1..k4 (Kannala-Brandt only)
  double max_theta = 1.6580627893946132;   // radians (95 deg); rays beyond are outside the lens

  // r(theta) and dr/dtheta.
  double radius(double theta) const;
  double radius_derivative(double theta) const;
  // Camera-frame ray -> raw pixel; nullopt if theta > max_theta or the ray is the zero vector.
  std::optional<Vec2> project(Vec3 ray) const;
  // Raw pixel -> unit camera-frame ray; nullopt when the pixel lies beyond r(max_theta).
  std::optional<Vec3> unproject(Vec2 pixel) const;
  // The theta with radius(theta) == r (Newton, |residual| < 1e-13); nullopt beyond max_theta.
  std::optional<double> theta_from_radius(double r) const;
};

struct GazeRay {
  Vec3 origin;     // headset frame, metres (the eye)
  Vec3 direction;  // headset frame, any non-zero length
};

struct Calibration {
  // Viewing sphere, headset frame.
  double sphere_radius = 10.0;  // metres
  Vec3 sphere_centre;
  // Equirectangular panorama.
  int pano_width = 2160;
  int pano_height = 2160;
  double pano_fov_h_deg = 180.0;
  double pano_fov_v_deg = 180.0;
  // Panorama-to-fisheye mapping.
  Mat3 camera_from_panorama = kIdentity3;
  FisheyeModel fisheye;
  // Raw side-by-side frame and the left square crop.
  int raw_width = 4320;
  int raw_height = 2160;
  double crop_x = 0.0;
  double crop_y = 0.0;
  double crop_width = 2160.0;
  double crop_height = 2160.0;
  int view_width = 2160;
  int view_height = 2160;

  // Throws gp::UserError naming the first bad field (`source` prefixes the message): positive
  // sizes and radius, fov in (0, 360] x (0, 180], orthonormal rotation, crop inside the raw
  // frame, r(theta) strictly increasing on [0, max_theta].
  void validate(const std::string& source = "calibration") const;
};

// Why a registration step produced no pixel.
enum class RegistrationStatus {
  kOk,
  kNoSphereHit,      // the ray never meets the sphere going forward (or has zero length)
  kOutsidePanorama,  // the hit lies outside the panorama's field of view
  kOutsideLens,      // the panorama direction is beyond the fisheye's max_theta
  kOutsideView,      // the raw pixel lies outside the crop (the pixel is still returned)
};
const char* to_string(RegistrationStatus status);

// --- the pieces (each the exact inverse of its partner) -------------------------------------
// Forward-most intersection of the ray with the sphere (the eye is normally inside it).
std::optional<Vec3> intersect_sphere(const GazeRay& ray, Vec3 centre, double radius);
// Unit panorama-frame direction <-> (longitude, latitude) radians.
Vec2 direction_to_lonlat(Vec3 dir);
Vec3 lonlat_to_direction(Vec2 lonlat);
// (longitude, latitude) <-> panorama pixel.
Vec2 lonlat_to_pano(const Calibration& c, Vec2 lonlat);
Vec2 pano_to_lonlat(const Calibration& c, Vec2 pano_pixel);
bool pano_contains(const Calibration& c, Vec2 pano_pixel);
// Panorama pixel <-> raw fisheye pixel (the calibrated panorama-to-fisheye mapping).
std::optional<Vec2> pano_to_raw(const Calibration& c, Vec2 pano_pixel);
std::optional<Vec2> raw_to_pano(const Calibration& c, Vec2 raw_pixel);
// Raw fisheye pixel <-> square view pixel.
Vec2 raw_to_view(const Calibration& c, Vec2 raw_pixel);
Vec2 view_to_raw(const Calibration& c, Vec2 view_pixel);
bool view_contains(const Calibration& c, Vec2 view_pixel);

// --- the chains -----------------------------------------------------------------------------
struct Registration {
  RegistrationStatus status = RegistrationStatus::kOk;
  std::optional<Vec2> view;  // set for kOk and kOutsideView
};
// Headset-frame gaze ray -> view pixel.
Registration register_gaze(const Calibration& c, const GazeRay& ray);
// View pixel -> the gaze ray from `eye` (headset frame) whose registration is that pixel;
// nullopt if the pixel is outside the lens or the panorama, or the eye is outside the sphere.
std::optional<GazeRay> view_to_gaze_ray(const Calibration& c, Vec2 view_pixel, Vec3 eye);

}  // namespace gp
