#include "prompt/json_util.h"

#include <fstream>
#include <sstream>

#include "core/error.h"

namespace gp::prompt::detail {

namespace fs = std::filesystem;

nlohmann::json read_json_file(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw UserError(path.string() + ": cannot open");
  std::stringstream s;
  s << in.rdbuf();
  try {
    return nlohmann::json::parse(s.str());
  } catch (const nlohmann::json::exception& e) {
    throw UserError(path.string() + ": not valid JSON: " + e.what());
  }
}

void write_text_atomic(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw UserError(tmp.string() + ": cannot create");
    out << text;
    out.flush();
    if (!out) throw UserError(tmp.string() + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw UserError(path.string() + ": cannot rename into place: " + ec.message());
}

void write_json_atomic(const fs::path& path, const nlohmann::json& j) { write_text_atomic(path, j.dump(2) + "\n"); }

const nlohmann::json& field(const nlohmann::json& obj, const std::string& name, const std::string& source) {
  if (!obj.is_object()) throw UserError(source + ": expected an object holding '" + name + "'");
  auto it = obj.find(name);
  if (it == obj.end()) throw UserError(source + ": field '" + name + "' is missing");
  return *it;
}

double number(const nlohmann::json& obj, const std::string& name, const std::string& source) {
  const auto& v = field(obj, name, source);
  if (!v.is_number()) throw UserError(source + ": field '" + name + "' must be a number, got " + v.dump());
  return v.get<double>();
}

int integer(const nlohmann::json& obj, const std::string& name, const std::string& source) {
  const auto& v = field(obj, name, source);
  if (!v.is_number_integer()) throw UserError(source + ": field '" + name + "' must be an integer, got " + v.dump());
  return v.get<int>();
}

}  // namespace gp::prompt::detail
