#pragma once
// The project's one JSON-file reader and writer (header-only target gp_json: gp_core +
// nlohmann-json). Reads name the file (and line, for JSONL) in every error; writes go through
// core/files.h, so they are atomic.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/files.h"

namespace gp {

// Parses a whole file; `Json` is nlohmann::json or nlohmann::ordered_json (keeps key order).
template <class Json = nlohmann::json>
Json read_json_file(const std::filesystem::path& path) {
  const std::string text = read_text_file(path);
  try {
    return Json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw UserError(path.string() + ": malformed JSON: " + e.what());
  }
}

// One JSON object per non-empty line.
template <class Json = nlohmann::json>
std::vector<Json> read_jsonl_file(const std::filesystem::path& path) {
  std::istringstream in(read_text_file(path));
  std::vector<Json> out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = path.string() + ":" + std::to_string(line_no);
    try {
      out.push_back(Json::parse(line));
    } catch (const nlohmann::json::exception& e) {
      throw UserError(where + ": malformed JSON line: " + e.what());
    }
    if (!out.back().is_object()) throw UserError(where + ": expected a JSON object");
  }
  return out;
}

// Pretty-printed with `indent` spaces and a final newline.
inline void write_json_atomic(const std::filesystem::path& path, const nlohmann::json& value,
                              int indent = 2) {
  write_text_atomic(path, value.dump(indent) + "\n");
}
inline void write_json_atomic(const std::filesystem::path& path, const nlohmann::ordered_json& value,
                              int indent = 2) {
  write_text_atomic(path, value.dump(indent) + "\n");
}

// Field access with messages "<source>: field '<name>' ...".
inline const nlohmann::json& json_field(const nlohmann::json& obj, const std::string& name,
                                        const std::string& source) {
  if (!obj.is_object()) throw UserError(source + ": expected an object holding '" + name + "'");
  auto it = obj.find(name);
  if (it == obj.end()) throw UserError(source + ": field '" + name + "' is missing");
  return *it;
}

inline double json_number(const nlohmann::json& obj, const std::string& name, const std::string& source) {
  const auto& v = json_field(obj, name, source);
  if (!v.is_number()) throw UserError(source + ": field '" + name + "' must be a number, got " + v.dump());
  return v.get<double>();
}

inline int json_integer(const nlohmann::json& obj, const std::string& name, const std::string& source) {
  const auto& v = json_field(obj, name, source);
  if (!v.is_number_integer())
    throw UserError(source + ": field '" + name + "' must be an integer, got " + v.dump());
  return v.get<int>();
}

}  // namespace gp
