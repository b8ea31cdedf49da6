// labels: unit
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <random>

#include "core/error.h"
#include "model/safetensors.h"

using namespace gp::model;

namespace {

std::vector<std::uint8_t> sample_file() {
  static const float a[6] = {1, 2, 3, 4, 5, 6};
  static const std::int64_t b[2] = {-7, 9};
  static const std::uint16_t c[3] = {0x3f80, 0x4000, 0x4040};
  return serialize_safetensors(
      {{"layer.weight", "F32", {2, 3}, {reinterpret_cast<const std::uint8_t*>(a), sizeof a}},
       {"ids", "I64", {2}, {reinterpret_cast<const std::uint8_t*>(b), sizeof b}},
       {"half", "BF16", {3}, {reinterpret_cast<const std::uint8_t*>(c), sizeof c}},
       {"empty", "F32", {0, 4}, {}}},
      {{"format", "pt"}});
}

std::vector<std::uint8_t> with_header(const std::string& header, std::size_t data_bytes) {
  std::vector<std::uint8_t> out(8 + header.size() + data_bytes, 0);
  for (int i = 0; i < 8; ++i) out[i] = static_cast<std::uint8_t>(header.size() >> (8 * i));
  if (!header.empty()) std::memcpy(out.data() + 8, header.data(), header.size());
  return out;
}

}  // namespace

TEST(Safetensors, RoundTripInMemoryAndOnDisk) {
  const auto bytes = sample_file();
  EXPECT_EQ((bytes[0] | bytes[1] << 8) % 8, 0) << "header padded to 8 bytes";
  SafetensorsFile f(bytes, "mem");
  ASSERT_EQ(f.header().tensors.size(), 4u);
  EXPECT_EQ(f.header().metadata.at("format"), "pt");
  EXPECT_EQ(f.info("layer.weight").shape, (std::vector<std::int64_t>{2, 3}));
  float a[6];
  std::memcpy(a, f.data("layer.weight").data(), sizeof a);
  EXPECT_EQ(a[5], 6.0f);
  std::int64_t b[2];
  std::memcpy(b, f.data("ids").data(), sizeof b);
  EXPECT_EQ(b[0], -7);
  EXPECT_EQ(f.data("empty").size(), 0u);
  EXPECT_FALSE(f.contains("nope"));
  EXPECT_THROW(f.info("nope"), gp::UserError);

  const auto path =
      std::filesystem::temp_directory_path() /
      ("gp_st_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + ".safetensors");
  const float w[2] = {0.5f, -1.5f};
  write_safetensors(path, {{"w", "F32", {2}, {reinterpret_cast<const std::uint8_t*>(w), sizeof w}}});
  SafetensorsFile g(path);
  float r[2];
  std::memcpy(r, g.data("w").data(), sizeof r);
  EXPECT_EQ(r[1], -1.5f);
  std::filesystem::remove(path);
}

TEST(Safetensors, WriterRejectsBadInput) {
  const float a[2] = {1, 2};
  std::span<const std::uint8_t> s(reinterpret_cast<const std::uint8_t*>(a), sizeof a);
  EXPECT_THROW(serialize_safetensors({{"x", "F32", {3}, s}}), gp::UserError);
  EXPECT_THROW(serialize_safetensors({{"x", "Q7", {2}, s}}), gp::UserError);
  EXPECT_THROW(serialize_safetensors({{"x", "F32", {2}, s}, {"x", "F32", {2}, s}}), gp::UserError);
}

TEST(Safetensors, HeaderValidationNamesTheProblem) {
  auto msg = [](const std::vector<std::uint8_t>& bytes) {
    try {
      SafetensorsFile f(bytes, "t.safetensors");
    } catch (const gp::UserError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(msg({1, 2, 3}).find("shorter"), std::string::npos);
  EXPECT_NE(msg(with_header("{", 0)).find("JSON"), std::string::npos);
  EXPECT_NE(msg(with_header("[]", 0)).find("object"), std::string::npos);
  EXPECT_NE(msg(with_header(R"({"a":{"dtype":"X","shape":[1],"data_offsets":[0,4]}})", 4)).find("dtype 'X'"),
            std::string::npos);
  EXPECT_NE(
      msg(with_header(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,4]}})", 4)).find("expected 8"),
      std::string::npos);
  EXPECT_NE(msg(with_header(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})", 2)).find("beyond"),
            std::string::npos);
  EXPECT_NE(
      msg(with_header(R"({"a":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}})", 4)).find("non-negative"),
      std::string::npos);
  EXPECT_NE(msg(with_header(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},)"
                            R"("b":{"dtype":"F32","shape":[1],"data_offsets":[2,6]}})",
                            6))
                .find("overlap"),
            std::string::npos);
  EXPECT_NE(msg(with_header(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})", 8)).find("hole"),
            std::string::npos);
  EXPECT_NE(
      msg(with_header(
              R"({"a":{"dtype":"U8","shape":[4294967296,4294967296,4294967296],"data_offsets":[0,1]}})", 1))
          .find("overflow"),
      std::string::npos);
  auto big = with_header("{}", 0);
  big[7] = 0x7f;
  EXPECT_NE(msg(big).find("exceeds"), std::string::npos);
  auto trunc = sample_file();
  trunc.resize(trunc.size() - 3);
  EXPECT_NE(msg(trunc).find("t.safetensors"), std::string::npos);
}

// Deterministic mutation fuzzing of the header parser: every mutated file either parses into
// a self-consistent index or throws gp::UserError; nothing else (no crash, no other exception).
TEST(Safetensors, FuzzHeaderParser) {
  const auto base = sample_file();
  const std::size_t header_end = 8 + (base[0] | base[1] << 8);
  std::mt19937_64 rng(20261213);
  int parsed = 0, rejected = 0;
  for (int iter = 0; iter < 20000; ++iter) {
    auto bytes = base;
    const int kind = static_cast<int>(rng() % 5);
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t span = std::min(bytes.size(), kind == 4 ? bytes.size() : header_end);
      if (span == 0) break;
      const std::size_t pos = rng() % span;
      switch (kind) {
        case 0:
          bytes[pos] = static_cast<std::uint8_t>(rng());
          break;  // random byte
        case 1:
          bytes[pos] = "0123456789[]{}\",:-eE. "[rng() % 22];
          break;  // JSON-ish byte
        case 2:
          bytes.erase(bytes.begin() + static_cast<std::ptrdiff_t>(pos));
          break;  // deletion
        case 3:
          bytes.insert(bytes.begin() + static_cast<std::ptrdiff_t>(pos), static_cast<std::uint8_t>(rng()));
          break;
        default:
          bytes.resize(pos);
          break;  // truncation
      }
    }
    try {
      SafetensorsFile f(bytes, "fuzz");
      std::uint64_t covered = 0;
      for (const auto& t : f.header().tensors) {
        ASSERT_LE(t.end, bytes.size() - f.header().data_offset);
        ASSERT_EQ(f.data(t.name).size(), t.end - t.begin);
        covered += t.end - t.begin;
      }
      ASSERT_EQ(covered, bytes.size() - f.header().data_offset);
      ++parsed;
    } catch (const gp::UserError&) {
      ++rejected;
    }
  }
  EXPECT_GT(rejected, 10000);
  EXPECT_GT(parsed, 0);  // some mutations (e.g. inside metadata strings) keep the file valid
}
