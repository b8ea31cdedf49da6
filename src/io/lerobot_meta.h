#pragma once
// Internal: parsing and validation of LeRobot metadata (info.json, JSONL, path templates).
// Shared by the reader and the writer; not a public API.

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <variant>
#include <vector>

namespace gp::io::detail {

// Reads and parses a JSON file; UserError naming the file when missing or malformed.
nlohmann::json read_json_file(const std::filesystem::path& path);
// Same, keeping the file's key order (info.json's feature order matters).
nlohmann::ordered_json read_ordered_json_file(const std::filesystem::path& path);
// Parses one JSON object per non-empty line.
std::vector<nlohmann::json> read_jsonl_file(const std::filesystem::path& path);
// Writes JSON with 4-space indentation (as LeRobot does).
void write_json_file(const std::filesystem::path& path, const nlohmann::json& value);
void write_json_file(const std::filesystem::path& path, const nlohmann::ordered_json& value);
// One JSONL line as Python's json.dumps writes it (", " and ": " separators, keys in order).
std::string python_json_line(const nlohmann::ordered_json& value);
// Writes `text` as is (JSONL files).
void write_text_file(const std::filesystem::path& path, const std::string& text);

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
std::int64_t get_int(const nlohmann::json& obj, const char* key, const std::string& file, std::int64_t min_value);

}  // namespace gp::io::detail
