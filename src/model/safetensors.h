#pragma once
// Safetensors files (https://huggingface.co/docs/safetensors): reading and writing, no torch.
//
// Layout: 8 bytes little-endian u64 N, then N bytes of UTF-8 JSON header, then the data
// buffer. The header maps tensor names to {"dtype", "shape", "data_offsets": [begin, end]}
// (byte offsets relative to the start of the data buffer) plus an optional "__metadata__"
// object of string -> string. Validation (every failure is gp::UserError naming the file and
// the field): N fits in the file and is at most kMaxHeaderBytes; the header is a JSON object;
// each dtype is known; each shape is a list of non-negative integers; end - begin equals
// numel * element size (no overflow); offsets lie inside the data buffer, do not overlap and
// cover it without holes (as the reference implementation requires).
//
// Thread-safety: SafetensorsFile is immutable after construction; concurrent reads are safe.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace gp::model {

inline constexpr std::uint64_t kMaxHeaderBytes = 100ull << 20;

// Element size in bytes of a safetensors dtype string ("F32", "BF16", "I64", ...); 0 when the
// dtype is unknown. Known: F64 F32 F16 BF16 I64 I32 I16 I8 U64 U32 U16 U8 BOOL.
std::size_t safetensors_dtype_size(std::string_view dtype);

struct SafeTensorInfo {
  std::string name;
  std::string dtype;                // safetensors spelling, e.g. "F32"
  std::vector<std::int64_t> shape;  // empty for a scalar
  std::uint64_t begin = 0;          // byte offsets into the data buffer
  std::uint64_t end = 0;
  std::int64_t numel() const;
};

struct SafetensorsHeader {
  std::vector<SafeTensorInfo> tensors;  // in header order
  std::map<std::string, std::string> metadata;
  std::uint64_t data_offset = 0;  // absolute file offset of the data buffer (8 + N)
};

// Parses and validates the header of a safetensors file given its first bytes (at least
// 8 + N of them, or the whole file) and the total file size. `what` names the file in errors.
SafetensorsHeader parse_safetensors_header(std::span<const std::uint8_t> bytes, std::uint64_t file_size,
                                           const std::string& what);

// A whole safetensors file read into memory and validated.
class SafetensorsFile {
 public:
  explicit SafetensorsFile(const std::filesystem::path& path);
  // From an in-memory copy of a file (e.g. for tests); `what` names it in errors.
  SafetensorsFile(std::vector<std::uint8_t> bytes, std::string what);

  const SafetensorsHeader& header() const { return header_; }
  const std::string& what() const { return what_; }
  bool contains(const std::string& name) const;
  const SafeTensorInfo& info(const std::string& name) const;  // UserError if absent
  // The tensor's raw little-endian bytes (row-major), valid while this object lives.
  std::span<const std::uint8_t> data(const std::string& name) const;

 private:
  void index();
  std::string what_;
  std::vector<std::uint8_t> bytes_;
  SafetensorsHeader header_;
  std::map<std::string, std::size_t> by_name_;
};

// One tensor to write: raw little-endian row-major bytes (size must equal numel * dtype size).
struct SafeTensorWrite {
  std::string name;
  std::string dtype;
  std::vector<std::int64_t> shape;
  std::span<const std::uint8_t> bytes;
};

// Serialises tensors (sorted by name, as the reference writer does; the header is padded with
// spaces to a multiple of 8 bytes) into a byte string.
std::vector<std::uint8_t> serialize_safetensors(const std::vector<SafeTensorWrite>& tensors,
                                                const std::map<std::string, std::string>& metadata = {});

// Writes atomically (core/files.h). UserError on I/O failure or
// invalid input (duplicate names, size mismatch, unknown dtype).
void write_safetensors(const std::filesystem::path& path, const std::vector<SafeTensorWrite>& tensors,
                       const std::map<std::string, std::string>& metadata = {});

}  // namespace gp::model
