// PNG I/O (src/io/png.*) and the `gazeprompt render` subcommand built on it.
#include <gtest/gtest.h>
#include <png.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/crosshair.h"
#include "core/error.h"
#include "io/png.h"
#include "support/prerequisite.h"

namespace fs = std::filesystem;

namespace gp {
namespace {

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / ("gp_png_test_" + std::to_string(::getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// Writes a PNG of any colour type with libpng directly (rows already in that layout).
void write_raw_png(const std::string& path, int w, int h, int color_type, int depth,
                   const std::vector<std::vector<png_byte>>& rows, const std::vector<png_color>& palette = {},
                   const std::vector<png_byte>& trns = {}) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_init_io(png, f);
  png_set_IHDR(png, info, w, h, depth, color_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  if (!palette.empty()) png_set_PLTE(png, info, palette.data(), static_cast<int>(palette.size()));
  if (!trns.empty()) png_set_tRNS(png, info, trns.data(), static_cast<int>(trns.size()), nullptr);
  png_write_info(png, info);
  for (const auto& r : rows) png_write_row(png, r.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  std::fclose(f);
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

ImageRGB8 pattern(int w, int h) {
  ImageRGB8 img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = img.view().pixel(x, y);
      p[0] = static_cast<std::uint8_t>(x * 7 + y);
      p[1] = static_cast<std::uint8_t>(y * 5);
      p[2] = static_cast<std::uint8_t>(x ^ y);
    }
  return img;
}

TEST(Png, RoundTripRgb) {
  TempDir dir;
  const ImageRGB8 img = pattern(37, 23);
  io::write_png(dir.file("a.png"), img.view());
  const ImageRGB8 back = io::read_png(dir.file("a.png"));
  EXPECT_EQ(back.width, 37);
  EXPECT_EQ(back.height, 23);
  EXPECT_EQ(back.data, img.data);
  // No temporary file is left behind.
  int n = 0;
  for (auto& e : fs::directory_iterator(dir.path())) n += e.is_regular_file();
  EXPECT_EQ(n, 1);
}

TEST(Png, WritesStridedViews) {
  TempDir dir;
  const ImageRGB8 img = pattern(20, 10);
  // A 12x6 window of it, starting at (3, 2): stride of the full image.
  ConstImageView window(img.view().pixel(3, 2), 12, 6, 3 * 20);
  io::write_png(dir.file("w.png"), window);
  const ImageRGB8 back = io::read_png(dir.file("w.png"));
  ASSERT_EQ(back.width, 12);
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 12; ++x)
      for (int k = 0; k < 3; ++k) ASSERT_EQ(back.view().pixel(x, y)[k], img.view().pixel(x + 3, y + 2)[k]);
}

TEST(Png, ReadsGreyPaletteRgbaAnd16Bit) {
  TempDir dir;
  write_raw_png(dir.file("g.png"), 3, 2, PNG_COLOR_TYPE_GRAY, 8, {{0, 100, 255}, {1, 2, 3}});
  ImageRGB8 g = io::read_png(dir.file("g.png"));
  EXPECT_EQ(g.data,
            (std::vector<std::uint8_t>{0, 0, 0, 100, 100, 100, 255, 255, 255, 1, 1, 1, 2, 2, 2, 3, 3, 3}));

  write_raw_png(dir.file("g1.png"), 8, 1, PNG_COLOR_TYPE_GRAY, 1, {{0b10100000}});
  ImageRGB8 g1 = io::read_png(dir.file("g1.png"));
  EXPECT_EQ(g1.data[0], 255);
  EXPECT_EQ(g1.data[3], 0);
  EXPECT_EQ(g1.data[6], 255);

  write_raw_png(dir.file("p.png"), 2, 1, PNG_COLOR_TYPE_PALETTE, 8, {{1, 0}}, {{10, 20, 30}, {200, 150, 100}},
                {255, 0});
  ImageRGB8 p = io::read_png(dir.file("p.png"));
  EXPECT_EQ(p.data, (std::vector<std::uint8_t>{200, 150, 100, 10, 20, 30}));

  write_raw_png(dir.file("rgba.png"), 2, 1, PNG_COLOR_TYPE_RGBA, 8, {{1, 2, 3, 0, 4, 5, 6, 255}});
  ImageRGB8 rgba = io::read_png(dir.file("rgba.png"));
  EXPECT_EQ(rgba.data, (std::vector<std::uint8_t>{1, 2, 3, 4, 5, 6}));

  write_raw_png(dir.file("ga.png"), 1, 1, PNG_COLOR_TYPE_GRAY_ALPHA, 8, {{77, 128}});
  EXPECT_EQ(io::read_png(dir.file("ga.png")).data, (std::vector<std::uint8_t>{77, 77, 77}));

  write_raw_png(dir.file("16.png"), 1, 1, PNG_COLOR_TYPE_RGB, 16, {{0x12, 0x34, 0xAB, 0xCD, 0xFF, 0xFF}});
  EXPECT_EQ(io::read_png(dir.file("16.png")).data, (std::vector<std::uint8_t>{0x12, 0xAB, 0xFF}));
}

TEST(Png, ErrorsNameThePath) {
  TempDir dir;
  auto expect_error = [](const std::string& path, const std::string& what) {
    try {
      io::read_png(path);
      FAIL() << "no error for " << path;
    } catch (const UserError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_error(dir.file("missing.png"), "cannot open");
  std::ofstream(dir.file("text.png")) << "hello, not a png";
  expect_error(dir.file("text.png"), "not a PNG");
  // A valid PNG cut in half.
  const ImageRGB8 img = pattern(64, 64);
  io::write_png(dir.file("full.png"), img.view());
  const auto size = fs::file_size(dir.file("full.png"));
  fs::copy_file(dir.file("full.png"), dir.file("cut.png"));
  fs::resize_file(dir.file("cut.png"), size / 2);
  expect_error(dir.file("cut.png"), "corrupt PNG");
  // Flipped bytes in the image data fail the CRC / zlib check.
  std::string bytes = slurp(dir.file("full.png"));
  for (std::size_t i = 60; i < 90; ++i) bytes[i] = static_cast<char>(bytes[i] ^ 0x5A);
  std::ofstream(dir.file("flip.png"), std::ios::binary) << bytes;
  expect_error(dir.file("flip.png"), "corrupt PNG");
}

TEST(Png, FailedWriteLeavesNothing) {
  TempDir dir;
  const ImageRGB8 img = pattern(4, 4);
  EXPECT_THROW(io::write_png(dir.file("no/such/dir/x.png"), img.view()), UserError);
  EXPECT_THROW(io::write_png(dir.file("empty.png"), ConstImageView{}), UserError);
  EXPECT_TRUE(fs::is_empty(dir.path()));
  // Overwriting replaces the old file.
  io::write_png(dir.file("x.png"), img.view());
  const ImageRGB8 other = pattern(2, 3);
  io::write_png(dir.file("x.png"), other.view());
  EXPECT_EQ(io::read_png(dir.file("x.png")).width, 2);
}

TEST(Png, GreyAndInMemoryEncodingsReadBack) {
  TempDir dir;
  std::vector<std::uint8_t> grey(5 * 3);
  for (std::size_t i = 0; i < grey.size(); ++i) grey[i] = static_cast<std::uint8_t>(17 * i);
  io::write_png_gray(dir.file("g.png"), grey, 5, 3);
  const ImageRGB8 g = io::read_png(dir.file("g.png"));  // grey is replicated to R=G=B on reading
  ASSERT_EQ(g.width, 5);
  ASSERT_EQ(g.height, 3);
  for (std::size_t i = 0; i < grey.size(); ++i)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(g.data[3 * i + c], grey[i]);
  EXPECT_THROW(io::write_png_gray(dir.file("bad.png"), grey, 4, 3), UserError);
  EXPECT_FALSE(fs::exists(dir.file("bad.png")));

  const ImageRGB8 img = pattern(6, 4);
  const std::vector<std::uint8_t> bytes = io::encode_png(img.view());
  std::ofstream(dir.file("mem.png"), std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  io::write_png(dir.file("file.png"), img.view());
  EXPECT_EQ(slurp(dir.file("mem.png")), slurp(dir.file("file.png")));
  EXPECT_EQ(io::read_png(dir.file("mem.png")).data, img.data);
}

// --- gazeprompt render -------------------------------------------------------------------

std::string binary() {
  const char* dir = std::getenv("GP_BIN_DIR");
  return std::string(dir ? dir : GP_SOURCE_DIR "/build/bin") + "/gazeprompt";
}

int run(const std::string& args, const std::string& log) {
  const int status = std::system((binary() + " " + args + " >" + log + " 2>&1").c_str());
  return WEXITSTATUS(status);
}

TEST(RenderCli, DrawsTheSameCrosshairAsTheLibrary) {
  GP_REQUIRE(fs::exists(binary()), "gazeprompt built at " << binary());
  TempDir dir;
  const ImageRGB8 img = pattern(224, 160);
  io::write_png(dir.file("in.png"), img.view());
  ASSERT_EQ(run("render --image " + dir.file("in.png") + " --gaze 100.5,40.25 --out " + dir.file("out.png"),
                dir.file("log")),
            0)
      << slurp(dir.file("log"));
  EXPECT_NE(slurp(dir.file("log")).find("drew crosshair at (100.50, 40.25)"), std::string::npos);
  ImageRGB8 expected = img;
  ASSERT_TRUE(draw_crosshair(expected.view(), {100.5, 40.25}));
  EXPECT_EQ(io::read_png(dir.file("out.png")).data, expected.data);

  ASSERT_EQ(
      run("render --image " + dir.file("in.png") + " --gaze 10,10 --opacity 0.3 --out " + dir.file("o3.png"),
          dir.file("log")),
      0);
  CrosshairStyle s;
  s.opacity = 0.3;
  ImageRGB8 e3 = img;
  draw_crosshair(e3.view(), {10, 10}, s);
  EXPECT_EQ(io::read_png(dir.file("o3.png")).data, e3.data);
}

TEST(RenderCli, OutsideGazeWritesUnchangedImageWithWarning) {
  GP_REQUIRE(fs::exists(binary()), "gazeprompt built at " << binary());
  TempDir dir;
  const ImageRGB8 img = pattern(50, 40);
  io::write_png(dir.file("in.png"), img.view());
  ASSERT_EQ(run("render --image " + dir.file("in.png") + " --gaze 50,10 --out " + dir.file("out.png"),
                dir.file("log")),
            0);
  EXPECT_NE(slurp(dir.file("log")).find("outside"), std::string::npos);
  EXPECT_EQ(io::read_png(dir.file("out.png")).data, img.data);
}

TEST(RenderCli, BadInputsExitNonZeroNamingThem) {
  GP_REQUIRE(fs::exists(binary()), "gazeprompt built at " << binary());
  TempDir dir;
  std::ofstream(dir.file("bad.png")) << "garbage";
  EXPECT_EQ(run("render --image " + dir.file("bad.png") + " --gaze 1,1 --out " + dir.file("o.png"),
                dir.file("log")),
            1);
  EXPECT_NE(slurp(dir.file("log")).find(dir.file("bad.png")), std::string::npos);
  EXPECT_FALSE(fs::exists(dir.file("o.png")));
  const ImageRGB8 img = pattern(8, 8);
  io::write_png(dir.file("in.png"), img.view());
  EXPECT_EQ(
      run("render --image " + dir.file("in.png") + " --gaze 1:2 --out " + dir.file("o.png"), dir.file("log")),
      1);
  EXPECT_EQ(run("render --image " + dir.file("in.png") + " --gaze 1,2x --out " + dir.file("o.png"),
                dir.file("log")),
            1);
  EXPECT_NE(slurp(dir.file("log")).find("--gaze"), std::string::npos);
  EXPECT_EQ(run("render --image " + dir.file("in.png") + " --gaze 1,2 --opacity 2 --out " + dir.file("o.png"),
                dir.file("log")),
            1);
  EXPECT_FALSE(fs::exists(dir.file("o.png")));
}

}  // namespace
}  // namespace gp
