#include "prompt/calibration.h"

#include <numbers>
#include <set>

#include "core/error.h"
#include "core/json_file.h"

namespace gp::prompt {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

void only_keys(const nlohmann::json& obj, const std::set<std::string>& allowed, const std::string& where) {
  if (!obj.is_object()) throw UserError(where + ": must be an object, got " + obj.dump());
  for (const auto& [k, v] : obj.items()) {
    if (!allowed.count(k)) throw UserError(where + ": unknown field '" + k + "'");
  }
}

Vec3 vec3(const nlohmann::json& v, const std::string& where) {
  if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() || !v[2].is_number())
    throw UserError(where + " must be an array of 3 numbers, got " + v.dump());
  return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

}  // namespace

Calibration calibration_from_json(const nlohmann::json& j, const std::string& source) {
  only_keys(j, {"sphere", "panorama", "camera_from_panorama", "fisheye", "raw", "crop", "view", "comment"},
            source);
  Calibration c;
  const auto& sphere = json_field(j, "sphere", source);
  only_keys(sphere, {"radius_m", "centre_m"}, source + ": sphere");
  c.sphere_radius = json_number(sphere, "radius_m", source + ": sphere");
  if (sphere.contains("centre_m"))
    c.sphere_centre = vec3(sphere["centre_m"], source + ": field 'sphere.centre_m'");

  const auto& pano = json_field(j, "panorama", source);
  only_keys(pano, {"width", "height", "fov_deg"}, source + ": panorama");
  c.pano_width = json_integer(pano, "width", source + ": panorama");
  c.pano_height = json_integer(pano, "height", source + ": panorama");
  if (pano.contains("fov_deg")) {
    const auto& f = pano["fov_deg"];
    if (!f.is_array() || f.size() != 2 || !f[0].is_number() || !f[1].is_number())
      throw UserError(source + ": field 'panorama.fov_deg' must be [horizontal, vertical] degrees, got " +
                      f.dump());
    c.pano_fov_h_deg = f[0].get<double>();
    c.pano_fov_v_deg = f[1].get<double>();
  }

  if (j.contains("camera_from_panorama")) {
    const auto& m = j["camera_from_panorama"];
    const std::string where = source + ": field 'camera_from_panorama'";
    if (!m.is_array() || m.size() != 3)
      throw UserError(where + " must be a 3x3 array of rows, got " + m.dump());
    for (int r = 0; r < 3; ++r) {
      const Vec3 row = vec3(m[r], where + " row " + std::to_string(r));
      c.camera_from_panorama[3 * r] = row.x;
      c.camera_from_panorama[3 * r + 1] = row.y;
      c.camera_from_panorama[3 * r + 2] = row.z;
    }
  }

  const auto& fe = json_field(j, "fisheye", source);
  only_keys(fe, {"model", "fx", "fy", "cx", "cy", "k", "max_theta_deg"}, source + ": fisheye");
  const auto& model = json_field(fe, "model", source + ": fisheye");
  if (model == "equidistant") {
    c.fisheye.kind = FisheyeKind::kEquidistant;
    if (fe.contains("k")) throw UserError(source + ": field 'fisheye.k' is only for model kannala_brandt");
  } else if (model == "kannala_brandt") {
    c.fisheye.kind = FisheyeKind::kKannalaBrandt;
    const auto& k = json_field(fe, "k", source + ": fisheye");
    if (!k.is_array() || k.size() != 4)
      throw UserError(source + ": field 'fisheye.k' must be [k1, k2, k3, k4], got " + k.dump());
    for (int i = 0; i < 4; ++i) {
      if (!k[i].is_number())
        throw UserError(source + ": field 'fisheye.k' must hold numbers, got " + k.dump());
      c.fisheye.k[i] = k[i].get<double>();
    }
  } else {
    throw UserError(source + ": field 'fisheye.model' must be \"equidistant\" or \"kannala_brandt\", got " +
                    model.dump());
  }
  c.fisheye.fx = json_number(fe, "fx", source + ": fisheye");
  c.fisheye.fy = json_number(fe, "fy", source + ": fisheye");
  c.fisheye.cx = json_number(fe, "cx", source + ": fisheye");
  c.fisheye.cy = json_number(fe, "cy", source + ": fisheye");
  if (fe.contains("max_theta_deg"))
    c.fisheye.max_theta = json_number(fe, "max_theta_deg", source + ": fisheye") * kDeg;

  const auto& raw = json_field(j, "raw", source);
  only_keys(raw, {"width", "height"}, source + ": raw");
  c.raw_width = json_integer(raw, "width", source + ": raw");
  c.raw_height = json_integer(raw, "height", source + ": raw");
  const auto& crop = json_field(j, "crop", source);
  only_keys(crop, {"x", "y", "width", "height"}, source + ": crop");
  c.crop_x = json_number(crop, "x", source + ": crop");
  c.crop_y = json_number(crop, "y", source + ": crop");
  c.crop_width = json_number(crop, "width", source + ": crop");
  c.crop_height = json_number(crop, "height", source + ": crop");
  c.view_width = static_cast<int>(c.crop_width);
  c.view_height = static_cast<int>(c.crop_height);
  if (j.contains("view")) {
    only_keys(j["view"], {"width", "height"}, source + ": view");
    c.view_width = json_integer(j["view"], "width", source + ": view");
    c.view_height = json_integer(j["view"], "height", source + ": view");
  }
  c.validate(source);
  return c;
}

nlohmann::json calibration_to_json(const Calibration& c) {
  nlohmann::json j;
  j["sphere"] = {{"radius_m", c.sphere_radius},
                 {"centre_m", {c.sphere_centre.x, c.sphere_centre.y, c.sphere_centre.z}}};
  j["panorama"] = {
      {"width", c.pano_width}, {"height", c.pano_height}, {"fov_deg", {c.pano_fov_h_deg, c.pano_fov_v_deg}}};
  const Mat3& m = c.camera_from_panorama;
  j["camera_from_panorama"] = {{m[0], m[1], m[2]}, {m[3], m[4], m[5]}, {m[6], m[7], m[8]}};
  nlohmann::json fe = {{"fx", c.fisheye.fx},
                       {"fy", c.fisheye.fy},
                       {"cx", c.fisheye.cx},
                       {"cy", c.fisheye.cy},
                       {"max_theta_deg", c.fisheye.max_theta / kDeg}};
  if (c.fisheye.kind == FisheyeKind::kEquidistant) {
    fe["model"] = "equidistant";
  } else {
    fe["model"] = "kannala_brandt";
    fe["k"] = {c.fisheye.k[0], c.fisheye.k[1], c.fisheye.k[2], c.fisheye.k[3]};
  }
  j["fisheye"] = fe;
  j["raw"] = {{"width", c.raw_width}, {"height", c.raw_height}};
  j["crop"] = {{"x", c.crop_x}, {"y", c.crop_y}, {"width", c.crop_width}, {"height", c.crop_height}};
  j["view"] = {{"width", c.view_width}, {"height", c.view_height}};
  return j;
}

Calibration load_calibration(const std::filesystem::path& path) {
  return calibration_from_json(read_json_file(path), path.string());
}

void save_calibration(const Calibration& c, const std::filesystem::path& path) {
  write_json_atomic(path, calibration_to_json(c));
}

}  // namespace gp::prompt
