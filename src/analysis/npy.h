#pragma once
// Reader for NumPy .npy files (format versions 1.0, 2.0 and 3.0): little-endian float32
// ('<f4') or float64 ('<f8') arrays in C order, any number of dimensions. Values are returned
// as float. Anything else (big-endian, Fortran order, other dtypes, truncated data) throws
// gp::UserError naming the file and the header field.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace gp::analysis {

struct NpyArray {
  std::vector<std::int64_t> shape;
  std::vector<float> values;  // row-major, product(shape) entries
};

NpyArray read_npy(const std::filesystem::path& path);
NpyArray parse_npy(const std::string& bytes, const std::string& source);

// Serialises a float32 C-order array (used by tests and by tools that export maps).
std::string encode_npy_f32(const std::vector<std::int64_t>& shape, const std::vector<float>& values);

}  // namespace gp::analysis
