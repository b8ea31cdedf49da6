#include "core/shard.h"

#include <cctype>

#include "core/error.h"

namespace gp {
namespace {

// A non-negative decimal integer that fits an int64 with room for the range arithmetic.
bool parse_count(const std::string& s, std::int64_t& out) {
  if (s.empty() || s.size() > 9) return false;
  out = 0;
  for (char c : s) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
    out = out * 10 + (c - '0');
  }
  return true;
}

}  // namespace

Shard Shard::parse(const std::string& spec, const std::string& what) {
  const auto slash = spec.find('/');
  Shard s;
  if (slash == std::string::npos || !parse_count(spec.substr(0, slash), s.index) ||
      !parse_count(spec.substr(slash + 1), s.count)) {
    throw UserError(what + " '" + spec + "': expected I/N with decimal integers, e.g. 0/4");
  }
  if (s.count < 1) throw UserError(what + " '" + spec + "': N must be at least 1");
  if (s.index >= s.count) {
    throw UserError(what + " '" + spec + "': I must be in 0.." + std::to_string(s.count - 1));
  }
  return s;
}

std::int64_t Shard::begin(std::int64_t items) const { return index * items / count; }
std::int64_t Shard::end(std::int64_t items) const { return (index + 1) * items / count; }

std::string Shard::to_string() const { return std::to_string(index) + "/" + std::to_string(count); }

}  // namespace gp
