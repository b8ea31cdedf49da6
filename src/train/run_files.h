#pragma once
// Small file helpers for run directories: atomic writes (temp + rename) and JSON reads whose
// errors name the file.
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

namespace gp::train {

void write_text_atomic(const std::filesystem::path& path, const std::string& text);
void write_json_atomic(const std::filesystem::path& path, const nlohmann::json& j);  // pretty, 2 spaces
nlohmann::json read_json(const std::filesystem::path& path);  // UserError naming the file

}  // namespace gp::train
