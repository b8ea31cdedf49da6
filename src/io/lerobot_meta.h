#pragma once
// Internal: parsing and validation of LeRobot metadata (info.json, JSONL, path templates).
// Shared by the reader and the writer; not a public API.

#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <variant>
#include <vector>

namespace gp::io::detail {

// One JSONL line as Python's json.dumps writes it (", " and ": " separators, keys in order).
std::string python_json_line(const nlohmann::ordered_json& value);

// Python str.format subset used by LeRobot's templates: "{name}" and "{name:0Nd}".
using TemplateValue = std::variant<std::int64_t, std::string>;
std::string format_template(const std::string& tmpl, const std::map<std::string, TemplateValue>& values,
                            const std::string& what);

// Validated view of info.json["features"][name].
struct FeatureInfo {
  std::string name;
  std::string dtype;
  std::vector<std::int64_t> shape;
  std::int64_t size = 1;  // product of shape
  bool is_visual() const { return dtype == "video" || dtype == "image"; }
  bool is_numeric() const;
};
// Validates info.json's required fields; `file` names it in messages.
// Features in file order.
std::vector<FeatureInfo> parse_features(const nlohmann::ordered_json& info, const std::string& file);
std::int64_t get_int(const nlohmann::json& obj, const char* key, const std::string& file,
                     std::int64_t min_value);

}  // namespace gp::io::detail
