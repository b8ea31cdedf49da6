#include "analysis/npy.h"

#include <cstring>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace gp::analysis {
namespace {

// Value of `key` in the header dict literal, e.g. "'descr': '<f4'" -> "'<f4'".
std::string dict_value(const std::string& header, const std::string& key, const std::string& source) {
  const auto k = header.find("'" + key + "'");
  if (k == std::string::npos) throw UserError(source + ": .npy header lacks '" + key + "'");
  auto v = header.find(':', k);
  if (v == std::string::npos) throw UserError(source + ": .npy header field '" + key + "' has no value");
  ++v;
  while (v < header.size() && header[v] == ' ') ++v;
  std::size_t end = v;
  if (v < header.size() && header[v] == '(') {
    end = header.find(')', v);
    if (end == std::string::npos) throw UserError(source + ": .npy header field 'shape' is not closed");
    return header.substr(v, end - v + 1);
  }
  while (end < header.size() && header[end] != ',' && header[end] != '}') ++end;
  auto s = header.substr(v, end - v);
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

}  // namespace

NpyArray parse_npy(const std::string& b, const std::string& source) {
  if (b.size() < 10 || b.compare(0, 6, "\x93NUMPY") != 0)
    throw UserError(source + ": not a .npy file (bad magic)");
  const int major = static_cast<unsigned char>(b[6]);
  std::size_t header_len = 0, offset = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(b[8]) | (static_cast<unsigned char>(b[9]) << 8);
    offset = 10;
  } else if (major == 2 || major == 3) {
    if (b.size() < 12) throw UserError(source + ": truncated .npy header");
    for (int i = 0; i < 4; ++i)
      header_len |= static_cast<std::size_t>(static_cast<unsigned char>(b[8 + i])) << (8 * i);
    offset = 12;
  } else {
    throw UserError(source + ": unsupported .npy format version " + std::to_string(major));
  }
  if (b.size() < offset + header_len) throw UserError(source + ": truncated .npy header");
  const std::string header = b.substr(offset, header_len);
  const std::string descr = dict_value(header, "descr", source);
  const std::string fortran = dict_value(header, "fortran_order", source);
  const std::string shape_s = dict_value(header, "shape", source);
  int item = 0;
  if (descr == "'<f4'" || descr == "'f4'") {
    item = 4;
  } else if (descr == "'<f8'" || descr == "'f8'") {
    item = 8;
  } else {
    throw UserError(source + ": .npy field 'descr' is " + descr + "; expected '<f4' or '<f8'");
  }
  if (fortran != "False")
    throw UserError(source + ": .npy field 'fortran_order' is " + fortran + "; only C order is supported");
  NpyArray a;
  std::int64_t count = 1;
  {
    if (shape_s.size() < 2 || shape_s.front() != '(' || shape_s.back() != ')')
      throw UserError(source + ": .npy field 'shape' is not a tuple: '" + shape_s + "'");
    std::string inner = shape_s.substr(1, shape_s.size() - 2);
    std::stringstream ss(inner);
    std::string tok;
    while (std::getline(ss, tok, ',')) {
      const auto first = tok.find_first_not_of(' ');
      if (first == std::string::npos) continue;
      try {
        a.shape.push_back(std::stoll(tok.substr(first)));
      } catch (const std::exception&) {
        throw UserError(source + ": .npy field 'shape' is not a tuple of integers: " + shape_s);
      }
      if (a.shape.back() < 0)
        throw UserError(source + ": .npy field 'shape' has a negative size: " + shape_s);
      // More values than the file has bytes cannot be stored in it (and would overflow).
      if (a.shape.back() > 0 && count > static_cast<std::int64_t>(b.size()) / a.shape.back())
        throw UserError(source + ": .npy field 'shape' " + shape_s +
                        " holds more values than the file has bytes");
      count *= a.shape.back();
    }
  }
  const std::size_t data = offset + header_len;
  if (b.size() - data < static_cast<std::size_t>(count) * item) {
    throw UserError(source + ": .npy data is truncated (" + std::to_string(b.size() - data) + " bytes for " +
                    std::to_string(count) + " values)");
  }
  a.values.resize(static_cast<std::size_t>(count));
  for (std::int64_t i = 0; i < count; ++i) {
    if (item == 4) {
      float f;
      std::memcpy(&f, b.data() + data + 4 * i, 4);
      a.values[i] = f;
    } else {
      double d;
      std::memcpy(&d, b.data() + data + 8 * i, 8);
      a.values[i] = static_cast<float>(d);
    }
  }
  return a;
}

NpyArray read_npy(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UserError(path.string() + ": cannot open");
  std::ostringstream b;
  b << in.rdbuf();
  return parse_npy(b.str(), path.string());
}

std::string encode_npy_f32(const std::vector<std::int64_t>& shape, const std::vector<float>& values) {
  std::string dims;  // numpy's tuple literal: "16, 16" or "5,"
  for (std::size_t i = 0; i < shape.size(); ++i) dims += (i ? ", " : "") + std::to_string(shape[i]);
  if (shape.size() == 1) dims += ",";
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + dims + "), }";
  const std::size_t total = 10 + header.size() + 1;
  header += std::string((64 - total % 64) % 64, ' ') + "\n";
  std::string out = "\x93NUMPY";
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(header.size() & 0xff);
  out += static_cast<char>(header.size() >> 8);
  out += header;
  out.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(float));
  return out;
}

}  // namespace gp::analysis
