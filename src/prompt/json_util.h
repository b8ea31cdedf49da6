#pragma once
// Small JSON file helpers of gp_prompt (internal). Errors: gp::UserError naming the file.

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace gp::prompt::detail {

nlohmann::json read_json_file(const std::filesystem::path& path);
// Writes `text` to path via a temporary file in the same directory and a rename.
void write_text_atomic(const std::filesystem::path& path, const std::string& text);
void write_json_atomic(const std::filesystem::path& path, const nlohmann::json& j);

// Field access with messages "<source>: field '<name>' ...".
const nlohmann::json& field(const nlohmann::json& obj, const std::string& name, const std::string& source);
double number(const nlohmann::json& obj, const std::string& name, const std::string& source);
int integer(const nlohmann::json& obj, const std::string& name, const std::string& source);

}  // namespace gp::prompt::detail
