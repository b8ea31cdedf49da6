#include "serve/msgpack_numpy.h"

#include <cstring>
#include <limits>

#include "core/error.h"

namespace gp::serve {
namespace {

constexpr std::size_t kMaxDepth = 64;

bool reference_everything(msgpack::type::object_type /*type*/, std::size_t /*size*/, void* /*user*/) {
  return true;
}

bool bin_equals(const msgpack::object& obj, std::string_view text) {
  return obj.type == msgpack::type::BIN && obj.via.bin.size == text.size() &&
         std::memcmp(obj.via.bin.ptr, text.data(), text.size()) == 0;
}

const msgpack::object* map_get_bin_key(const msgpack::object& map, std::string_view key) {
  for (std::uint32_t i = 0; i < map.via.map.size; ++i) {
    if (bin_equals(map.via.map.ptr[i].key, key)) return &map.via.map.ptr[i].val;
  }
  return nullptr;
}

const msgpack::object* map_get_str_key(const msgpack::object& map, std::string_view key) {
  for (std::uint32_t i = 0; i < map.via.map.size; ++i) {
    const msgpack::object& k = map.via.map.ptr[i].key;
    if (k.type == msgpack::type::STR && std::string_view(k.via.str.ptr, k.via.str.size) == key) {
      return &map.via.map.ptr[i].val;
    }
  }
  return nullptr;
}

std::string type_name(const msgpack::object& obj) {
  switch (obj.type) {
    case msgpack::type::NIL:
      return "nil";
    case msgpack::type::BOOLEAN:
      return "bool";
    case msgpack::type::POSITIVE_INTEGER:
    case msgpack::type::NEGATIVE_INTEGER:
      return "int";
    case msgpack::type::FLOAT32:
    case msgpack::type::FLOAT64:
      return "float";
    case msgpack::type::STR:
      return "str";
    case msgpack::type::BIN:
      return "bin";
    case msgpack::type::ARRAY:
      return "array";
    case msgpack::type::MAP:
      return "map";
    case msgpack::type::EXT:
      return "ext";
  }
  return "unknown";
}

std::string quoted(std::string_view path) { return "'" + std::string(path) + "'"; }

}  // namespace

Frame unpack_frame(const char* data, std::size_t size, std::string_view what) {
  if (size == 0) throw UserError(std::string(what) + ": empty message");
  // Every array element takes at least one byte and every map pair two, so these bounds cost
  // nothing for honest frames and stop a 5-byte "array of 4 billion" from allocating.
  const msgpack::unpack_limit limit(size, size / 2 + 1, size, size, size, kMaxDepth);
  Frame frame;
  std::size_t offset = 0;
  try {
    frame.handle_ = msgpack::unpack(data, size, offset, reference_everything, nullptr, limit);
  } catch (const msgpack::insufficient_bytes&) {
    throw UserError(std::string(what) + ": truncated msgpack (" + std::to_string(size) + " bytes)");
  } catch (const msgpack::depth_size_overflow&) {
    throw UserError(std::string(what) + ": msgpack nested deeper than " + std::to_string(kMaxDepth));
  } catch (const std::exception& e) {
    throw UserError(std::string(what) + ": malformed msgpack (" + e.what() + ")");
  }
  if (offset != size) {
    throw UserError(std::string(what) + ": " + std::to_string(size - offset) +
                    " trailing bytes after the msgpack object");
  }
  return frame;
}

std::size_t dtype_itemsize(std::string_view dtype) {
  auto bad = [&](const std::string& why) { return UserError("dtype '" + std::string(dtype) + "': " + why); };
  if (dtype.size() < 3) throw bad("not a numpy dtype string");
  const char order = dtype[0];
  if (order != '<' && order != '>' && order != '|' && order != '=') throw bad("bad byte order character");
  const char kind = dtype[1];
  if (kind == 'V' || kind == 'O' || kind == 'c') throw bad("unsupported dtype kind (openpi rejects V, O, c)");
  if (std::string_view("biufmMSU").find(kind) == std::string_view::npos) throw bad("unknown dtype kind");
  std::size_t n = 0;
  for (char ch : dtype.substr(2)) {
    if (ch < '0' || ch > '9') throw bad("bad item size");
    n = n * 10 + static_cast<std::size_t>(ch - '0');
    if (n > 1u << 20) throw bad("item size too large");
  }
  if (n == 0) throw bad("item size 0");
  if (kind == 'U') n *= 4;  // numpy 'U' counts UCS-4 characters
  return n;
}

bool is_ndarray(const msgpack::object& obj) {
  return obj.type == msgpack::type::MAP && map_get_bin_key(obj, "__ndarray__") != nullptr;
}

bool is_npgeneric(const msgpack::object& obj) {
  return obj.type == msgpack::type::MAP && map_get_bin_key(obj, "__npgeneric__") != nullptr;
}

NdArrayView as_ndarray(const msgpack::object& obj, std::string_view path) {
  if (!is_ndarray(obj)) {
    throw UserError(quoted(path) + ": expected an ndarray (map with b'__ndarray__'), got " + type_name(obj));
  }
  const msgpack::object* data = map_get_bin_key(obj, "data");
  const msgpack::object* dtype = map_get_bin_key(obj, "dtype");
  const msgpack::object* shape = map_get_bin_key(obj, "shape");
  if (data == nullptr || dtype == nullptr || shape == nullptr) {
    throw UserError(quoted(path) + ": ndarray lacks one of b'data', b'dtype', b'shape'");
  }
  if (data->type != msgpack::type::BIN) {
    throw UserError(quoted(path) + ": ndarray data must be bin, got " + type_name(*data));
  }
  if (dtype->type != msgpack::type::STR) {
    throw UserError(quoted(path) + ": ndarray dtype must be str, got " + type_name(*dtype));
  }
  if (shape->type != msgpack::type::ARRAY) {
    throw UserError(quoted(path) + ": ndarray shape must be an array, got " + type_name(*shape));
  }
  NdArrayView view;
  view.dtype = std::string_view(dtype->via.str.ptr, dtype->via.str.size);
  std::size_t count = 1;
  for (std::uint32_t i = 0; i < shape->via.array.size; ++i) {
    const msgpack::object& d = shape->via.array.ptr[i];
    if (d.type != msgpack::type::POSITIVE_INTEGER) {
      throw UserError(quoted(path) + ": ndarray shape entries must be non-negative ints, got " +
                      type_name(d));
    }
    if (d.via.u64 > (1ull << 40)) throw UserError(quoted(path) + ": ndarray dimension too large");
    view.shape.push_back(static_cast<std::int64_t>(d.via.u64));
    count *= static_cast<std::size_t>(d.via.u64);
    if (count > (1ull << 40)) throw UserError(quoted(path) + ": ndarray too large");
  }
  std::size_t itemsize = 0;
  try {
    itemsize = dtype_itemsize(view.dtype);
  } catch (const UserError& e) {
    throw UserError(quoted(path) + ": " + e.what());
  }
  view.data = reinterpret_cast<const std::uint8_t*>(data->via.bin.ptr);
  view.size = data->via.bin.size;
  if (view.size != count * itemsize) {
    throw UserError(quoted(path) + ": ndarray data has " + std::to_string(view.size) + " bytes, dtype '" +
                    std::string(view.dtype) + "' and its shape need " + std::to_string(count * itemsize));
  }
  return view;
}

const msgpack::object* find_path(const msgpack::object& root, std::string_view path) {
  if (root.type != msgpack::type::MAP) return nullptr;
  if (const msgpack::object* whole = map_get_str_key(root, path)) return whole;
  for (std::size_t cut = path.rfind('/'); cut != std::string_view::npos && cut > 0;
       cut = path.rfind('/', cut - 1)) {
    const msgpack::object* head = map_get_str_key(root, path.substr(0, cut));
    if (head != nullptr && head->type == msgpack::type::MAP) {
      if (const msgpack::object* found = find_path(*head, path.substr(cut + 1))) return found;
    }
  }
  return nullptr;
}

std::optional<std::string_view> as_str(const msgpack::object& obj) {
  if (obj.type != msgpack::type::STR) return std::nullopt;
  return std::string_view(obj.via.str.ptr, obj.via.str.size);
}

std::string with_top_level_key(std::string_view frame, std::string_view key, std::string_view packed_value,
                               std::string_view what) {
  const Frame decoded = unpack_frame(frame.data(), frame.size(), what);
  const msgpack::object& root = decoded.root();
  if (root.type != msgpack::type::MAP) {
    throw UserError(std::string(what) + ": expected a msgpack map, got " + type_name(root));
  }
  msgpack::sbuffer out(frame.size() + packed_value.size() + key.size() + 16);
  msgpack::packer<msgpack::sbuffer> pk(out);
  if (map_get_str_key(root, key) == nullptr) {
    const auto lead = static_cast<std::uint8_t>(frame[0]);
    std::size_t header = 1;
    if (lead == 0xde) header = 3;
    if (lead == 0xdf) header = 5;
    pk.pack_map(root.via.map.size + 1);
    out.write(frame.data() + header, frame.size() - header);
  } else {
    // Rare: the upstream already uses our key. Re-encode the other pairs.
    pk.pack_map(root.via.map.size);
    for (std::uint32_t i = 0; i < root.via.map.size; ++i) {
      const msgpack::object_kv& kv = root.via.map.ptr[i];
      if (kv.key.type == msgpack::type::STR &&
          std::string_view(kv.key.via.str.ptr, kv.key.via.str.size) == key) {
        continue;
      }
      pk.pack(kv.key);
      pk.pack(kv.val);
    }
  }
  pk.pack_str(static_cast<std::uint32_t>(key.size()));
  pk.pack_str_body(key.data(), static_cast<std::uint32_t>(key.size()));
  out.write(packed_value.data(), packed_value.size());
  return std::string(out.data(), out.size());
}

}  // namespace gp::serve
