#pragma once
// The calibration file of the gaze-registration chain (core/geometry.h), a JSON document:
//
// {
//   "sphere":   {"radius_m": 10.0, "centre_m": [0, 0, 0]},          // headset frame, metres
//   "panorama": {"width": 2160, "height": 2160, "fov_deg": [180, 180]},  // VR180 equirect
//   "camera_from_panorama": [[1,0,0],[0,1,0],[0,0,1]],              // optional, default identity
//   "fisheye":  {"model": "kannala_brandt",                         // or "equidistant"
//                "fx": 687.5, "fy": 687.5, "cx": 1080, "cy": 1080,  // raw-frame pixels
//                "k": [k1, k2, k3, k4],                             // kannala_brandt only
//                "max_theta_deg": 95},                              // optional, default 95
//   "raw":  {"width": 4320, "height": 2160},                         // side-by-side frame
//   "crop": {"x": 0, "y": 0, "width": 2160, "height": 2160},         // the left square
//   "view": {"width": 2160, "height": 2160}                          // optional, default crop size
// }
// Frames, units and the pixel convention are core/geometry.h's (cx, cy: pixel centres at
// +0.5; add 0.5 to an OpenCV principal point). Unknown keys are rejected so a misspelt field
// cannot silently fall back to a default.
//
// Errors: gp::UserError naming the file and the field. Thread-safe (pure functions).

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "core/geometry.h"

namespace gp::prompt {

Calibration calibration_from_json(const nlohmann::json& j, const std::string& source);
nlohmann::json calibration_to_json(const Calibration& c);
Calibration load_calibration(const std::filesystem::path& path);
// Writes atomically (temporary file, then rename).
void save_calibration(const Calibration& c, const std::filesystem::path& path);

}  // namespace gp::prompt
