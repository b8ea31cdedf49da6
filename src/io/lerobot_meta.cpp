#include "io/lerobot_meta.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>

#include "core/error.h"

namespace gp::io::detail {

namespace {
void python_json(const nlohmann::ordered_json& v, std::string& out) {
  if (v.is_object()) {
    out += '{';
    bool first = true;
    for (const auto& [k, x] : v.items()) {
      if (!first) out += ", ";
      first = false;
      out += nlohmann::ordered_json(k).dump();
      out += ": ";
      python_json(x, out);
    }
    out += '}';
  } else if (v.is_array()) {
    out += '[';
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (i) out += ", ";
      python_json(v[i], out);
    }
    out += ']';
  } else {
    out += v.dump();
  }
}
}  // namespace

std::string python_json_line(const nlohmann::ordered_json& value) {
  std::string out;
  python_json(value, out);
  return out;
}

std::string format_template(const std::string& tmpl, const std::map<std::string, TemplateValue>& values,
                            const std::string& what) {
  std::string out;
  for (std::size_t i = 0; i < tmpl.size();) {
    if (tmpl[i] != '{') {
      out += tmpl[i++];
      continue;
    }
    const std::size_t close = tmpl.find('}', i);
    if (close == std::string::npos) throw UserError(what + ": unterminated '{' in template '" + tmpl + "'");
    const std::string field = tmpl.substr(i + 1, close - i - 1);
    const std::size_t colon = field.find(':');
    const std::string name = field.substr(0, colon);
    const std::string spec = colon == std::string::npos ? "" : field.substr(colon + 1);
    auto it = values.find(name);
    if (it == values.end())
      throw UserError(what + ": unknown field '{" + name + "}' in template '" + tmpl + "'");
    if (const auto* s = std::get_if<std::string>(&it->second)) {
      out += *s;
    } else {
      const std::int64_t v = std::get<std::int64_t>(it->second);
      int width = 0;
      if (!spec.empty()) {
        if (spec.back() != 'd' || spec.size() > 4) {
          throw UserError(what + ": unsupported format '" + spec + "' in template '" + tmpl + "'");
        }
        for (std::size_t k = 0; k + 1 < spec.size(); ++k) {
          if (spec[k] < '0' || spec[k] > '9') throw UserError(what + ": unsupported format '" + spec + "'");
          width = width * 10 + (spec[k] - '0');
        }
      }
      std::string digits = std::to_string(v < 0 ? -v : v);
      if (static_cast<int>(digits.size()) < width - (v < 0 ? 1 : 0)) {
        digits.insert(0, width - (v < 0 ? 1 : 0) - digits.size(), '0');
      }
      out += (v < 0 ? "-" : "") + digits;
    }
    i = close + 1;
  }
  return out;
}

bool FeatureInfo::is_numeric() const {
  static const char* kNumeric[] = {"float32", "float64", "float16", "int8",   "int16",  "int32",
                                   "int64",   "uint8",   "uint16",  "uint32", "uint64", "bool"};
  for (const char* t : kNumeric) {
    if (dtype == t) return true;
  }
  return false;
}

std::int64_t get_int(const nlohmann::json& obj, const char* key, const std::string& file,
                     std::int64_t min_value) {
  auto it = obj.find(key);
  if (it == obj.end()) throw UserError(file + ": missing field '" + key + "'");
  std::int64_t v = 0;
  if (it->is_number_integer()) {
    v = it->get<std::int64_t>();
  } else if (it->is_number_float() && std::isfinite(it->get<double>()) &&
             it->get<double>() == std::floor(it->get<double>()) && std::abs(it->get<double>()) < 9e15) {
    v = static_cast<std::int64_t>(it->get<double>());
  } else {
    throw UserError(file + ": field '" + key + "' must be an integer, got " + it->dump());
  }
  if (v < min_value) {
    throw UserError(file + ": field '" + key + "' must be >= " + std::to_string(min_value) + ", got " +
                    it->dump());
  }
  return v;
}

std::vector<FeatureInfo> parse_features(const nlohmann::ordered_json& info, const std::string& file) {
  if (!info.is_object()) throw UserError(file + ": expected a JSON object at top level");
  auto fit = info.find("features");
  if (fit == info.end() || !fit->is_object())
    throw UserError(file + ": field 'features' missing or not an object");
  std::vector<FeatureInfo> out;
  for (auto it = fit->begin(); it != fit->end(); ++it) {
    const std::string where = file + ": feature '" + it.key() + "'";
    const auto& spec = it.value();
    if (!spec.is_object()) throw UserError(where + " is not an object");
    FeatureInfo f;
    f.name = it.key();
    auto d = spec.find("dtype");
    if (d == spec.end() || !d->is_string()) throw UserError(where + ": 'dtype' missing or not a string");
    f.dtype = d->get<std::string>();
    auto s = spec.find("shape");
    if (s == spec.end() || !s->is_array() || s->empty())
      throw UserError(where + ": 'shape' missing or not a list");
    for (const auto& dim : *s) {
      if (!dim.is_number_integer() || dim.get<std::int64_t>() <= 0 || dim.get<std::int64_t>() > (1 << 24)) {
        throw UserError(where + ": bad shape entry " + dim.dump());
      }
      f.shape.push_back(dim.get<std::int64_t>());
      if (f.size > std::numeric_limits<std::int32_t>::max() / f.shape.back())
        throw UserError(where + ": shape too large");
      f.size *= f.shape.back();
    }
    out.push_back(std::move(f));
  }
  return out;
}

}  // namespace gp::io::detail
