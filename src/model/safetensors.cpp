#include "model/safetensors.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <system_error>

#include "core/error.h"
#include "core/files.h"

namespace gp::model {
namespace {

std::uint64_t read_u64_le(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

[[noreturn]] void fail(const std::string& what, const std::string& msg) {
  throw UserError(what + ": " + msg);
}

std::uint64_t checked_byte_size(const std::vector<std::int64_t>& shape, std::size_t elem,
                                const std::string& what, const std::string& name) {
  std::uint64_t n = elem;
  for (std::int64_t d : shape) {
    if (d < 0) fail(what, "tensor '" + name + "': negative dimension " + std::to_string(d));
    if (d != 0 && n > std::numeric_limits<std::uint64_t>::max() / static_cast<std::uint64_t>(d)) {
      fail(what, "tensor '" + name + "': shape overflows");
    }
    n *= static_cast<std::uint64_t>(d);
  }
  return n;
}

}  // namespace

std::size_t safetensors_dtype_size(std::string_view dtype) {
  if (dtype == "F64" || dtype == "I64" || dtype == "U64") return 8;
  if (dtype == "F32" || dtype == "I32" || dtype == "U32") return 4;
  if (dtype == "F16" || dtype == "BF16" || dtype == "I16" || dtype == "U16") return 2;
  if (dtype == "I8" || dtype == "U8" || dtype == "BOOL") return 1;
  return 0;
}

std::int64_t SafeTensorInfo::numel() const {
  std::int64_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

SafetensorsHeader parse_safetensors_header(std::span<const std::uint8_t> bytes, std::uint64_t file_size,
                                           const std::string& what) {
  if (file_size < 8 || bytes.size() < 8)
    fail(what, "not a safetensors file: shorter than the 8-byte header length");
  const std::uint64_t n = read_u64_le(bytes.data());
  if (n > kMaxHeaderBytes) fail(what, "header length " + std::to_string(n) + " exceeds the limit");
  if (n > file_size - 8) {
    fail(what, "truncated: header length " + std::to_string(n) + " but the file has " +
                   std::to_string(file_size) + " bytes");
  }
  if (bytes.size() < 8 + n) fail(what, "truncated header");
  const auto* begin = reinterpret_cast<const char*>(bytes.data() + 8);
  nlohmann::json j = nlohmann::json::parse(begin, begin + n, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) fail(what, "header is not valid JSON");
  if (!j.is_object()) fail(what, "header is not a JSON object");

  SafetensorsHeader header;
  header.data_offset = 8 + n;
  const std::uint64_t data_size = file_size - header.data_offset;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& name = it.key();
    const auto& v = it.value();
    if (name == "__metadata__") {
      if (!v.is_object()) fail(what, "__metadata__ must be an object of strings");
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string()) fail(what, "__metadata__ field '" + m.key() + "' is not a string");
        header.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    if (!v.is_object()) fail(what, "tensor '" + name + "': entry is not an object");
    SafeTensorInfo info;
    info.name = name;
    auto d = v.find("dtype");
    if (d == v.end() || !d->is_string()) fail(what, "tensor '" + name + "': missing string field 'dtype'");
    info.dtype = d->get<std::string>();
    const std::size_t elem = safetensors_dtype_size(info.dtype);
    if (elem == 0) fail(what, "tensor '" + name + "': unknown dtype '" + info.dtype + "'");
    auto s = v.find("shape");
    if (s == v.end() || !s->is_array()) fail(what, "tensor '" + name + "': missing array field 'shape'");
    for (const auto& dim : *s) {
      if (!dim.is_number_integer() ||
          (dim.is_number_integer() && !dim.is_number_unsigned() && dim.get<std::int64_t>() < 0)) {
        fail(what, "tensor '" + name + "': shape entries must be non-negative integers, got " + dim.dump());
      }
      const std::uint64_t u = dim.get<std::uint64_t>();
      if (u > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
        fail(what, "tensor '" + name + "': dimension too large");
      }
      info.shape.push_back(static_cast<std::int64_t>(u));
    }
    auto o = v.find("data_offsets");
    if (o == v.end() || !o->is_array() || o->size() != 2 || !(*o)[0].is_number_unsigned() ||
        !(*o)[1].is_number_unsigned()) {
      fail(what, "tensor '" + name + "': 'data_offsets' must be two non-negative integers");
    }
    info.begin = (*o)[0].get<std::uint64_t>();
    info.end = (*o)[1].get<std::uint64_t>();
    if (info.begin > info.end) fail(what, "tensor '" + name + "': data_offsets begin > end");
    if (info.end > data_size) {
      fail(what, "tensor '" + name + "': data_offsets end " + std::to_string(info.end) +
                     " beyond the data buffer of " + std::to_string(data_size) + " bytes (truncated file?)");
    }
    const std::uint64_t want = checked_byte_size(info.shape, elem, what, name);
    if (info.end - info.begin != want) {
      fail(what, "tensor '" + name + "': " + std::to_string(info.end - info.begin) + " bytes for dtype " +
                     info.dtype + " and its shape, expected " + std::to_string(want));
    }
    header.tensors.push_back(std::move(info));
  }
  std::vector<const SafeTensorInfo*> sorted;
  for (const auto& t : header.tensors) sorted.push_back(&t);
  std::sort(sorted.begin(), sorted.end(), [](const SafeTensorInfo* a, const SafeTensorInfo* b) {
    return a->begin != b->begin ? a->begin < b->begin : a->end < b->end;
  });
  std::uint64_t cursor = 0;
  for (const auto* t : sorted) {
    if (t->begin != cursor) {
      fail(what, "tensor '" + t->name + "': data_offsets " +
                     (t->begin < cursor ? "overlap" : "leave a hole") + " at byte " + std::to_string(cursor));
    }
    cursor = t->end;
  }
  if (cursor != data_size) {
    fail(what, "data buffer has " + std::to_string(data_size) + " bytes but the tensors cover " +
                   std::to_string(cursor));
  }
  return header;
}

SafetensorsFile::SafetensorsFile(const std::filesystem::path& path) : what_(path.string()) {
  bytes_ = read_file_bytes(path);
  index();
}

SafetensorsFile::SafetensorsFile(std::vector<std::uint8_t> bytes, std::string what)
    : what_(std::move(what)), bytes_(std::move(bytes)) {
  index();
}

void SafetensorsFile::index() {
  header_ = parse_safetensors_header(bytes_, bytes_.size(), what_);
  for (std::size_t i = 0; i < header_.tensors.size(); ++i) by_name_[header_.tensors[i].name] = i;
}

bool SafetensorsFile::contains(const std::string& name) const { return by_name_.count(name) != 0; }

const SafeTensorInfo& SafetensorsFile::info(const std::string& name) const {
  auto it = by_name_.find(name);
  if (it == by_name_.end()) throw UserError(what_ + ": no tensor named '" + name + "'");
  return header_.tensors[it->second];
}

std::span<const std::uint8_t> SafetensorsFile::data(const std::string& name) const {
  const auto& t = info(name);
  return {bytes_.data() + header_.data_offset + t.begin, static_cast<std::size_t>(t.end - t.begin)};
}

std::vector<std::uint8_t> serialize_safetensors(const std::vector<SafeTensorWrite>& tensors,
                                                const std::map<std::string, std::string>& metadata) {
  std::vector<const SafeTensorWrite*> sorted;
  std::set<std::string> names;
  for (const auto& t : tensors) {
    if (t.name == "__metadata__" || !names.insert(t.name).second) {
      throw UserError("safetensors write: duplicate or reserved tensor name '" + t.name + "'");
    }
    const std::size_t elem = safetensors_dtype_size(t.dtype);
    if (elem == 0)
      throw UserError("safetensors write: tensor '" + t.name + "': unknown dtype '" + t.dtype + "'");
    if (checked_byte_size(t.shape, elem, "safetensors write", t.name) != t.bytes.size()) {
      throw UserError("safetensors write: tensor '" + t.name +
                      "': byte count does not match dtype and shape");
    }
    sorted.push_back(&t);
  }
  std::sort(sorted.begin(), sorted.end(), [](auto* a, auto* b) { return a->name < b->name; });
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  if (!metadata.empty()) {
    nlohmann::ordered_json m = nlohmann::ordered_json::object();
    for (const auto& [k, v] : metadata) m[k] = v;
    j["__metadata__"] = m;
  }
  std::uint64_t offset = 0;
  for (const auto* t : sorted) {
    j[t->name] = {
        {"dtype", t->dtype}, {"shape", t->shape}, {"data_offsets", {offset, offset + t->bytes.size()}}};
    offset += t->bytes.size();
  }
  std::string header = j.dump();
  while (header.size() % 8 != 0) header.push_back(' ');
  std::vector<std::uint8_t> out;
  out.reserve(8 + header.size() + offset);
  const std::uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::uint8_t>(n >> (8 * i)));
  out.insert(out.end(), header.begin(), header.end());
  for (const auto* t : sorted) out.insert(out.end(), t->bytes.begin(), t->bytes.end());
  return out;
}

void write_safetensors(const std::filesystem::path& path, const std::vector<SafeTensorWrite>& tensors,
                       const std::map<std::string, std::string>& metadata) {
  const auto bytes = serialize_safetensors(tensors, metadata);
  write_file_atomic(path, bytes);
}

}  // namespace gp::model
