#pragma once
// openpi's msgpack-numpy wire dialect (openpi_client/msgpack_numpy.py, openpi-client 0.1.2;
// facts in shared/specs/openpi-protocol.md section 1.5):
//   ndarray      -> map {bin"__ndarray__": true, bin"data": bin <C-order bytes>,
//                        bin"dtype": str <numpy dtype.str, e.g. "|u1", "<f4">,
//                        bin"shape": array of ints}
//   numpy scalar -> map {bin"__npgeneric__": true, bin"data": <int|float|bool>, bin"dtype": str}
// The marker keys are msgpack bin (Python bytes); ordinary keys ("prompt", "images") are str.
// Not the PyPI msgpack-numpy dialect ({nd, type, kind, shape, data}).
//
// Decoding is zero-copy: a Frame's str/bin payloads point into the caller's buffer, which must
// outlive the Frame and stay unmoved. Every function that sees peer data throws gp::UserError
// naming the key path and the offending value; none aborts on bad input. Thread-safety: pure
// functions; a Frame is immutable after unpack_frame.

#include <cstddef>
#include <cstdint>
#include <msgpack.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace gp::serve {

// A decoded ndarray; `data` points into the frame buffer.
struct NdArrayView {
  std::string_view dtype;           // numpy dtype.str, e.g. "|u1"
  std::vector<std::int64_t> shape;  // numpy shape (C order)
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;  // bytes, == itemsize * prod(shape)
};

// One decoded msgpack message. The object tree refers into the original buffer.
class Frame {
 public:
  const msgpack::object& root() const { return handle_.get(); }

 private:
  friend Frame unpack_frame(const char* data, std::size_t size, std::string_view what);
  msgpack::object_handle handle_;
};

// Decodes exactly one msgpack object that spans [data, data + size). Sizes of arrays, maps,
// str and bin are bounded by `size` and nesting depth by 64, so hostile frames cannot make the
// decoder allocate more than a small multiple of the frame. `what` names the frame in errors
// ("request", "upstream response"). Throws gp::UserError on malformed, truncated or trailing data.
Frame unpack_frame(const char* data, std::size_t size, std::string_view what);

// Bytes per element of a numpy dtype string such as "|u1", "<f4", ">i8", "|b1".
// Throws gp::UserError for kinds openpi rejects (V, O, c) and for unparsable strings.
std::size_t dtype_itemsize(std::string_view dtype);

// True when `obj` is a map holding the bin key "__ndarray__" (what openpi's decoder tests).
bool is_ndarray(const msgpack::object& obj);
bool is_npgeneric(const msgpack::object& obj);

// Decodes an ndarray map; throws gp::UserError naming `path` when it is not one, or when data,
// dtype or shape are missing, of the wrong msgpack type, negative, or inconsistent in size.
NdArrayView as_ndarray(const msgpack::object& obj, std::string_view path);

// The value at `path` inside nested maps with str keys. A '/' in the path may be part of a key
// ("observation/image", DROID/LIBERO) or separate nesting levels ("images/cam_high", ALOHA):
// at each level the longest prefix (up to a '/' or the end) that names a key is tried first,
// then shorter ones. nullptr when nothing matches.
const msgpack::object* find_path(const msgpack::object& root, std::string_view path);

namespace detail {
// openpi-client's Packer writes the ndarray/npgeneric map keys as msgpack bin (Python bytes).
template <class Stream>
void pack_bin_key(msgpack::packer<Stream>& pk, std::string_view key) {
  pk.pack_bin(static_cast<std::uint32_t>(key.size()));
  pk.pack_bin_body(key.data(), static_cast<std::uint32_t>(key.size()));
}
template <class Stream>
void pack_str(msgpack::packer<Stream>& pk, std::string_view v) {
  pk.pack_str(static_cast<std::uint32_t>(v.size()));
  pk.pack_str_body(v.data(), static_cast<std::uint32_t>(v.size()));
}
}  // namespace detail

// Encoders producing byte-for-byte what openpi-client's Packer produces for the same value.
template <class Stream>
void pack_ndarray(msgpack::packer<Stream>& pk, std::string_view dtype, std::span<const std::int64_t> shape,
                  const void* data, std::size_t size) {
  pk.pack_map(4);
  detail::pack_bin_key(pk, "__ndarray__");
  pk.pack_true();
  detail::pack_bin_key(pk, "data");
  pk.pack_bin(static_cast<std::uint32_t>(size));
  pk.pack_bin_body(static_cast<const char*>(data), static_cast<std::uint32_t>(size));
  detail::pack_bin_key(pk, "dtype");
  detail::pack_str(pk, dtype);
  detail::pack_bin_key(pk, "shape");
  pk.pack_array(static_cast<std::uint32_t>(shape.size()));
  for (std::int64_t d : shape) pk.pack(d);
}

// A numpy scalar; T is the Python value `item()` gives (bool, an integer type or double).
template <class Stream, class T>
void pack_npgeneric(msgpack::packer<Stream>& pk, std::string_view dtype, T value) {
  pk.pack_map(3);
  detail::pack_bin_key(pk, "__npgeneric__");
  pk.pack_true();
  detail::pack_bin_key(pk, "data");
  pk.pack(value);
  detail::pack_bin_key(pk, "dtype");
  detail::pack_str(pk, dtype);
}

// Convenience: the str value of a msgpack object, or nullopt if it is not a str.
std::optional<std::string_view> as_str(const msgpack::object& obj);

// Returns `frame` (one msgpack map, e.g. an upstream response) with `key` set to the already
// packed msgpack value `packed_value`. Existing pairs keep their exact bytes and order; the new
// pair goes last (replacing an existing `key` if present). Throws gp::UserError when `frame`
// is not a map.
std::string with_top_level_key(std::string_view frame, std::string_view key, std::string_view packed_value,
                               std::string_view what);

}  // namespace gp::serve
