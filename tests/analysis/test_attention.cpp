#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "analysis/attention.h"
#include "analysis/npy.h"
#include "analysis/report.h"
#include "core/error.h"
#include "io/png.h"

namespace gp::analysis {
namespace {
namespace fs = std::filesystem;

// A 16x16 map with a Gaussian bump at (cx, cy) (cells) over a uniform floor.
std::vector<float> bump(double cx, double cy, double sigma = 2.0) {
  std::vector<float> v(256);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x)
      v[y * 16 + x] = static_cast<float>(
          0.2 + std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (2 * sigma * sigma)));
  return v;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream b;
  b << in.rdbuf();
  return b.str();
}

void write(const fs::path& p, const std::string& bytes) { std::ofstream(p, std::ios::binary) << bytes; }

class Attention : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("gp_attention_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "a");
    fs::create_directories(dir_ / "b");
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(Attention, NpyRoundTripAndErrors) {
  const auto v = bump(3, 4);
  const auto a = parse_npy(encode_npy_f32({16, 16}, v), "x.npy");
  EXPECT_EQ(a.shape, (std::vector<std::int64_t>{16, 16}));
  EXPECT_EQ(a.values, v);
  // A float64 file as numpy writes it (header padded to 64 bytes).
  std::string h = "{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }";
  h += std::string(128 - 10 - h.size() - 1, ' ') + "\n";  // total header 128 bytes
  std::string f64 = std::string("\x93NUMPY\x01\x00", 8) + static_cast<char>(h.size()) + '\0' + h;
  const double d[3] = {0.5, 1.5, -2.0};
  f64.append(reinterpret_cast<const char*>(d), sizeof d);
  const auto b = parse_npy(f64, "y.npy");
  EXPECT_EQ(b.shape, (std::vector<std::int64_t>{3}));
  EXPECT_FLOAT_EQ(b.values[2], -2.0f);
  EXPECT_THROW(parse_npy("not numpy", "z.npy"), UserError);
  std::string i8 = f64;
  i8.replace(i8.find("<f8"), 3, "<i8");
  try {
    parse_npy(i8, "i.npy");
    ADD_FAILURE();
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("i.npy: .npy field 'descr' is '<i8'"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(parse_npy(f64.substr(0, f64.size() - 4), "t.npy"), UserError);  // truncated
  // Found by fuzz_npy: an empty 'shape' value threw std::out_of_range, and a shape whose product
  // overflows int64 was undefined behaviour; both are clear errors now.
  auto with_header = [](const std::string& dict) {
    return std::string("\x93NUMPY\x01\x00", 8) + static_cast<char>(dict.size()) + '\0' + dict;
  };
  try {
    parse_npy(with_header("{'descr': '<f8', 'fortran_order': False, 'shape':}"), "e.npy");
    ADD_FAILURE();
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("e.npy: .npy field 'shape' is not a tuple"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(
      parse_npy(
          with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967296, 8), }"),
          "o.npy"),
      UserError);
}

TEST_F(Attention, DivergenceOrdersShiftsAndMatchesStats) {
  // Condition B's attention moves further from A's in each frame: JSD must grow.
  for (int i = 0; i < 4; ++i) {
    write(dir_ / "a" / ("f" + std::to_string(i) + ".npy"), encode_npy_f32({16, 16}, bump(4, 8)));
    write(dir_ / "b" / ("f" + std::to_string(i) + ".npy"), encode_npy_f32({16, 16}, bump(4 + 3 * i, 8)));
  }
  const auto a = load_attention_maps(dir_ / "a");
  const auto b = load_attention_maps(dir_ / "b");
  ASSERT_EQ(a.size(), 4u);
  const auto c = compare_attention(a, b);
  ASSERT_EQ(c.frames.size(), 4u);
  EXPECT_NEAR(c.frames[0].jsd, 0.0, 1e-12);
  for (int i = 1; i < 4; ++i) EXPECT_GT(c.frames[i].jsd, c.frames[i - 1].jsd);
  EXPECT_LT(c.frames[3].jsd, std::log(2.0));
  const auto m1 = bump(4, 8), m2 = bump(13, 8);
  EXPECT_NEAR(c.frames[3].jsd, stats::js_divergence(std::span<const float>(m1), std::span<const float>(m2)),
              1e-9);
  EXPECT_NEAR(c.mean_jsd, (c.frames[0].jsd + c.frames[1].jsd + c.frames[2].jsd + c.frames[3].jsd) / 4, 1e-12);
  const auto c2 = compare_attention(a, b, stats::LogBase::kTwo);
  EXPECT_NEAR(c2.mean_jsd, c.mean_jsd / std::log(2.0), 1e-12);
}

TEST_F(Attention, StackedFileAndMismatches) {
  std::vector<float> stack;
  for (int i = 0; i < 3; ++i) {
    const auto m = bump(2 + i, 3);
    stack.insert(stack.end(), m.begin(), m.end());
  }
  write(dir_ / "s.npy", encode_npy_f32({3, 16, 16}, stack));
  const auto s = load_attention_maps(dir_ / "s.npy");
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[2].name, "frame_2");
  EXPECT_NEAR(compare_attention(s, s).mean_jsd, 0.0, 1e-12);
  write(dir_ / "small.npy", encode_npy_f32({3, 8, 8}, std::vector<float>(192, 1.0f)));
  EXPECT_THROW(compare_attention(s, load_attention_maps(dir_ / "small.npy")), UserError);
  write(dir_ / "two.npy", encode_npy_f32({2, 16, 16}, std::vector<float>(512, 1.0f)));
  EXPECT_THROW(compare_attention(s, load_attention_maps(dir_ / "two.npy")), UserError);
  EXPECT_THROW(load_attention_maps(dir_ / "missing"), UserError);
}

TEST_F(Attention, WritesOverlaysAndCliReports) {
  write(dir_ / "a" / "f0.npy", encode_npy_f32({16, 16}, bump(4, 4)));
  write(dir_ / "b" / "f0.npy", encode_npy_f32({16, 16}, bump(11, 11)));
  io::write_png((dir_ / "a" / "f0.png").string(), ImageRGB8(224, 224).view());
  const auto a = load_attention_maps(dir_ / "a");
  const auto b = load_attention_maps(dir_ / "b");
  const auto c = compare_attention(a, b);
  const auto files = write_attention_outputs(dir_ / "out", a, b, c, dir_ / "a");
  ASSERT_EQ(files.size(), 3u);
  const std::string bytes = slurp(dir_ / "out" / "f0.png");
  EXPECT_EQ(png_size(bytes, "f0.png"), (std::pair<int, int>{452, 224}));
  // The heatmap's peak is bright (viridis yellow) at the bump, dark far away.
  const ImageRGB8 h = render_heatmap(a[0], 224);
  const auto px = [&](int x, int y) { return h.data[3 * (y * 224 + x) + 1]; };  // green channel
  EXPECT_GT(px(4 * 14 + 7, 4 * 14 + 7), 200);
  EXPECT_LT(px(200, 200), 90);
  const std::string s = slurp(dir_ / "out" / "f0.svg");
  EXPECT_NE(s.find("opacity=\"0.55\""), std::string::npos);  // over the frame
  const char* bin = std::getenv("GP_BIN_DIR");
  ASSERT_NE(bin, nullptr);
  const std::string cmd = std::string(bin) + "/gazeprompt analyze attention --a " + (dir_ / "a").string() +
                          " --b " + (dir_ / "b").string() + " --json";
  FILE* f = popen(cmd.c_str(), "r");
  ASSERT_NE(f, nullptr);
  std::string out;
  char buf[512];
  while (fgets(buf, sizeof buf, f)) out += buf;
  EXPECT_EQ(pclose(f), 0) << out;
  EXPECT_NE(out.find("\"mean_jsd\""), std::string::npos) << out;
  char expect[64];
  std::snprintf(expect, sizeof expect, "%.6f", c.mean_jsd);
  EXPECT_NE(out.find(std::string(expect).substr(0, 6)), std::string::npos) << out;
}

}  // namespace
}  // namespace gp::analysis
