// The openpi msgpack-numpy codec: byte-exact agreement with openpi-client's Packer, round trips,
// and hostile inputs (truncation at every length, bad fields, size bombs, deep nesting).
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "core/error.h"
#include "serve/msgpack_numpy.h"

namespace gp::serve {
namespace {

std::string from_hex(const std::string& hex) {
  std::string out;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2)
    out.push_back(static_cast<char>(std::stoi(hex.substr(i, 2), nullptr, 16)));
  return out;
}

// Produced by openpi-client 0.1.2 (msgpack_numpy.packb) for
//   {'state': np.arange(3, dtype=np.float32),
//    'images': {'cam_high': np.arange(12, dtype=np.uint8).reshape(2, 2, 3)},
//    'prompt': 'pick', 'n': np.int32(-7), 'f': np.float32(0.5), 'b': np.bool_(True)}
const std::string kOpenpiGolden = from_hex(
    "86a5737461746584c40b5f5f6e6461727261795f5fc3c40464617461c40c000000000000803f00000040c4056474797065a33c66"
    "34c4"
    "0573686170659103a6696d6167657381a863616d5f6869676884c40b5f5f6e6461727261795f5fc3c40464617461c40c00010203"
    "0405"
    "060708090a0bc4056474797065a37c7531c405736861706593020203a670726f6d7074a47069636ba16e83c40d5f5f6e7067656e"
    "6572"
    "69635f5fc3c40464617461f9c4056474797065a33c6934a16683c40d5f5f6e7067656e657269635f5fc3c40464617461cb3fe000"
    "0000"
    "000000c4056474797065a33c6634a16283c40d5f5f6e7067656e657269635f5fc3c40464617461c3c4056474797065a37c6231");

template <class F>
std::string packed(F&& body) {
  msgpack::sbuffer buf;
  msgpack::packer<msgpack::sbuffer> pk(buf);
  body(pk);
  return std::string(buf.data(), buf.size());
}

TEST(MsgpackNumpy, DecodesOpenpiClientBytes) {
  const Frame f = unpack_frame(kOpenpiGolden.data(), kOpenpiGolden.size(), "golden");
  const msgpack::object* head = find_path(f.root(), "images/cam_high");
  ASSERT_NE(head, nullptr);
  const NdArrayView img = as_ndarray(*head, "images/cam_high");
  EXPECT_EQ(img.dtype, "|u1");
  EXPECT_EQ(img.shape, (std::vector<std::int64_t>{2, 2, 3}));
  ASSERT_EQ(img.size, 12u);
  for (int i = 0; i < 12; ++i) EXPECT_EQ(img.data[i], i);
  // Zero copy: the pixels are inside the caller's buffer.
  EXPECT_GE(reinterpret_cast<const char*>(img.data), kOpenpiGolden.data());
  EXPECT_LT(reinterpret_cast<const char*>(img.data), kOpenpiGolden.data() + kOpenpiGolden.size());

  const NdArrayView state = as_ndarray(*find_path(f.root(), "state"), "state");
  EXPECT_EQ(state.dtype, "<f4");
  ASSERT_EQ(state.size, 12u);
  float v[3];
  std::memcpy(v, state.data, 12);
  EXPECT_EQ(v[0], 0.0f);
  EXPECT_EQ(v[2], 2.0f);
  EXPECT_EQ(as_str(*find_path(f.root(), "prompt")).value(), "pick");
  EXPECT_TRUE(is_npgeneric(*find_path(f.root(), "n")));
  EXPECT_FALSE(is_ndarray(*find_path(f.root(), "n")));
  EXPECT_EQ(find_path(f.root(), "images/cam_low"), nullptr);
}

TEST(MsgpackNumpy, EncodesExactlyLikeOpenpiClient) {
  const std::vector<std::uint8_t> pixels = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11};
  const float state[3] = {0.0f, 1.0f, 2.0f};
  const std::vector<std::int64_t> img_shape = {2, 2, 3};
  const std::vector<std::int64_t> state_shape = {3};
  const std::string ours = packed([&](auto& pk) {
    pk.pack_map(6);
    pk.pack(std::string("state"));
    pack_ndarray(pk, "<f4", state_shape, state, sizeof(state));
    pk.pack(std::string("images"));
    pk.pack_map(1);
    pk.pack(std::string("cam_high"));
    pack_ndarray(pk, "|u1", img_shape, pixels.data(), pixels.size());
    pk.pack(std::string("prompt"));
    pk.pack(std::string("pick"));
    pk.pack(std::string("n"));
    pack_npgeneric(pk, "<i4", std::int64_t{-7});
    pk.pack(std::string("f"));
    pack_npgeneric(pk, "<f4", 0.5);
    pk.pack(std::string("b"));
    pack_npgeneric(pk, "|b1", true);
  });
  EXPECT_EQ(ours, kOpenpiGolden);
}

TEST(MsgpackNumpy, RoundTripsShapesAndDtypes) {
  struct Case {
    std::string dtype;
    std::vector<std::int64_t> shape;
    std::size_t itemsize;
  };
  const std::vector<Case> cases = {{"|u1", {224, 224, 3}, 1}, {"<f4", {50, 14}, 4}, {"<f8", {}, 8},
                                   {"|b1", {7}, 1},           {"<i8", {0, 5}, 8},   {">i2", {3, 1, 1, 2}, 2}};
  for (const Case& c : cases) {
    std::size_t n = c.itemsize;
    for (auto d : c.shape) n *= static_cast<std::size_t>(d);
    std::vector<std::uint8_t> bytes(n);
    for (std::size_t i = 0; i < n; ++i) bytes[i] = static_cast<std::uint8_t>(i * 31 + 7);
    const std::string buf =
        packed([&](auto& pk) { pack_ndarray(pk, c.dtype, c.shape, bytes.data(), bytes.size()); });
    const Frame f = unpack_frame(buf.data(), buf.size(), "case");
    const NdArrayView back = as_ndarray(f.root(), "x");
    EXPECT_EQ(back.dtype, c.dtype);
    EXPECT_EQ(back.shape, c.shape);
    ASSERT_EQ(back.size, n);
    EXPECT_TRUE(n == 0 || std::memcmp(back.data, bytes.data(), n) == 0) << c.dtype;
  }
}

TEST(MsgpackNumpy, DtypeItemsize) {
  EXPECT_EQ(dtype_itemsize("|u1"), 1u);
  EXPECT_EQ(dtype_itemsize("<f4"), 4u);
  EXPECT_EQ(dtype_itemsize(">i8"), 8u);
  EXPECT_EQ(dtype_itemsize("<U3"), 12u);
  for (const char* bad : {"", "u1", "|O8", "<c16", "|V4", "<f", "<fx", "?f4", "<q4", "<f0"}) {
    EXPECT_THROW(dtype_itemsize(bad), UserError) << bad;
  }
}

TEST(MsgpackNumpy, EveryTruncationIsAUserError) {
  for (std::size_t n = 0; n < kOpenpiGolden.size(); ++n) {
    EXPECT_THROW(unpack_frame(kOpenpiGolden.data(), n, "request"), UserError) << n;
  }
  const std::string trailing = kOpenpiGolden + "\x01";
  try {
    unpack_frame(trailing.data(), trailing.size(), "request");
    FAIL() << "trailing byte accepted";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("trailing"), std::string::npos) << e.what();
  }
}

TEST(MsgpackNumpy, SizeBombsAndDeepNestingAreRejected) {
  const std::string array_bomb = from_hex("ddffffffff");  // array32 claiming 4e9 elements
  EXPECT_THROW(unpack_frame(array_bomb.data(), array_bomb.size(), "r"), UserError);
  const std::string map_bomb = from_hex("dfffffffff");
  EXPECT_THROW(unpack_frame(map_bomb.data(), map_bomb.size(), "r"), UserError);
  const std::string bin_bomb = from_hex("c6ffffffff00");
  EXPECT_THROW(unpack_frame(bin_bomb.data(), bin_bomb.size(), "r"), UserError);
  std::string deep(1000, '\x91');  // [[[[...]]]]
  deep.push_back('\xc0');
  EXPECT_THROW(unpack_frame(deep.data(), deep.size(), "r"), UserError);
  const std::string reserved = from_hex("c1");  // never-used byte
  EXPECT_THROW(unpack_frame(reserved.data(), reserved.size(), "r"), UserError);
}

TEST(MsgpackNumpy, MalformedNdarraysNameThePath) {
  auto expect_error = [](const std::string& buf, const std::string& needle) {
    const Frame f = unpack_frame(buf.data(), buf.size(), "r");
    try {
      as_ndarray(f.root(), "images/cam_high");
      FAIL() << "accepted: " << needle;
    } catch (const UserError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("images/cam_high"), std::string::npos) << msg;
      EXPECT_NE(msg.find(needle), std::string::npos) << msg;
    }
  };
  const std::vector<std::int64_t> shape = {2, 2, 3};
  const std::vector<std::uint8_t> px(11);
  expect_error(packed([&](auto& pk) { pack_ndarray(pk, "|u1", shape, px.data(), px.size()); }), "11 bytes");
  expect_error(packed([&](auto& pk) { pack_ndarray(pk, "|O8", shape, px.data(), px.size()); }),
               "unsupported");
  expect_error(packed([](auto& pk) { pk.pack(std::string("not an array")); }), "str");
  expect_error(packed([](auto& pk) {
                 pk.pack_map(2);
                 pk.pack_bin(11);
                 pk.pack_bin_body("__ndarray__", 11);
                 pk.pack_true();
                 pk.pack_bin(4);
                 pk.pack_bin_body("data", 4);
                 pk.pack_bin(0);
               }),
               "lacks");
  expect_error(packed([](auto& pk) {
                 pk.pack_map(4);
                 pk.pack_bin(11);
                 pk.pack_bin_body("__ndarray__", 11);
                 pk.pack_true();
                 pk.pack_bin(4);
                 pk.pack_bin_body("data", 4);
                 pk.pack_bin(0);
                 pk.pack_bin(5);
                 pk.pack_bin_body("dtype", 5);
                 pk.pack(std::string("|u1"));
                 pk.pack_bin(5);
                 pk.pack_bin_body("shape", 5);
                 pk.pack_array(1);
                 pk.pack(-1);
               }),
               "non-negative");
  // The marker must be a bin key, as openpi's decoder checks b"__ndarray__".
  const std::string str_marker = packed([](auto& pk) {
    pk.pack_map(1);
    pk.pack(std::string("__ndarray__"));
    pk.pack_true();
  });
  const Frame f = unpack_frame(str_marker.data(), str_marker.size(), "r");
  EXPECT_FALSE(is_ndarray(f.root()));
}

TEST(MsgpackNumpy, FindPathHandlesSlashesInKeysAndNesting) {
  const std::string buf = packed([](auto& pk) {
    pk.pack_map(3);
    pk.pack(std::string("observation/image"));
    pk.pack(1);
    pk.pack(std::string("observation"));
    pk.pack_map(1);
    pk.pack(std::string("wrist"));
    pk.pack(2);
    pk.pack(std::string("a"));
    pk.pack_map(1);
    pk.pack(std::string("b/c"));
    pk.pack_map(1);
    pk.pack(std::string("d"));
    pk.pack(3);
  });
  const Frame f = unpack_frame(buf.data(), buf.size(), "r");
  ASSERT_NE(find_path(f.root(), "observation/image"), nullptr);
  EXPECT_EQ(find_path(f.root(), "observation/image")->as<int>(), 1);
  EXPECT_EQ(find_path(f.root(), "observation/wrist")->as<int>(), 2);
  EXPECT_EQ(find_path(f.root(), "a/b/c/d")->as<int>(), 3);
  EXPECT_EQ(find_path(f.root(), "a/b"), nullptr);
  EXPECT_EQ(find_path(f.root(), "/a"), nullptr);
  EXPECT_EQ(find_path(f.root(), "zzz"), nullptr);
}

TEST(MsgpackNumpy, WithTopLevelKeyKeepsPairsAndGrowsTheHeader) {
  for (int n : {0, 1, 14, 15, 16, 70000}) {
    const std::string frame = packed([&](auto& pk) {
      pk.pack_map(n);
      for (int i = 0; i < n; ++i) {
        pk.pack(std::string("k") + std::to_string(i));
        pk.pack(i);
      }
    });
    const std::string value = packed([](auto& pk) { pk.pack(std::string("v")); });
    const std::string out = with_top_level_key(frame, "gazeprompt", value, "upstream response");
    const Frame f = unpack_frame(out.data(), out.size(), "out");
    ASSERT_EQ(f.root().type, msgpack::type::MAP);
    ASSERT_EQ(f.root().via.map.size, static_cast<std::uint32_t>(n + 1)) << n;
    for (int i = 0; i < n; ++i) EXPECT_EQ(f.root().via.map.ptr[i].val.as<int>(), i);
    EXPECT_EQ(as_str(*find_path(f.root(), "gazeprompt")).value(), "v");
  }
  // An existing key is replaced, not duplicated.
  const std::string frame = packed([](auto& pk) {
    pk.pack_map(2);
    pk.pack(std::string("gazeprompt"));
    pk.pack(1);
    pk.pack(std::string("actions"));
    pk.pack(2);
  });
  const std::string value = packed([](auto& pk) { pk.pack(3); });
  const std::string out = with_top_level_key(frame, "gazeprompt", value, "upstream response");
  const Frame f = unpack_frame(out.data(), out.size(), "out");
  ASSERT_EQ(f.root().via.map.size, 2u);
  EXPECT_EQ(find_path(f.root(), "gazeprompt")->as<int>(), 3);
  EXPECT_EQ(find_path(f.root(), "actions")->as<int>(), 2);
  const std::string not_map = packed([](auto& pk) { pk.pack(5); });
  EXPECT_THROW(with_top_level_key(not_map, "gazeprompt", value, "upstream response"), UserError);
}

}  // namespace
}  // namespace gp::serve
