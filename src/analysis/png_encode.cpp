#include "analysis/png_encode.h"

#include <array>
#include <cstdint>
#include <fstream>

#include "core/error.h"

namespace gp::analysis {
namespace {

std::uint32_t crc32(const std::string& data, std::size_t begin, std::size_t end) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t n = 0; n < 256; ++n) {
      std::uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = c & 1 ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xffffffffu;
  for (std::size_t i = begin; i < end; ++i) c = table[(c ^ static_cast<unsigned char>(data[i])) & 0xff] ^ (c >> 8);
  return c ^ 0xffffffffu;
}

void put32(std::string& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out += static_cast<char>((v >> s) & 0xff);
}

void chunk(std::string& out, const char* type, const std::string& payload) {
  put32(out, static_cast<std::uint32_t>(payload.size()));
  const std::size_t start = out.size();
  out += type;
  out += payload;
  put32(out, crc32(out, start, out.size()));
}

}  // namespace

std::string encode_png(const ImageRGB8& im) {
  if (im.width <= 0 || im.height <= 0) throw UserError("encode_png: empty image");
  std::string raw;  // filter byte 0 + row
  raw.reserve(static_cast<std::size_t>(im.height) * (3 * im.width + 1));
  for (int y = 0; y < im.height; ++y) {
    raw += '\0';
    raw.append(reinterpret_cast<const char*>(im.data.data()) + static_cast<std::size_t>(y) * 3 * im.width, 3 * im.width);
  }
  std::string z = "\x78\x01";
  for (std::size_t pos = 0; pos < raw.size() || pos == 0;) {
    const std::size_t len = std::min<std::size_t>(65535, raw.size() - pos);
    const bool last = pos + len == raw.size();
    z += static_cast<char>(last ? 1 : 0);
    z += static_cast<char>(len & 0xff);
    z += static_cast<char>(len >> 8);
    z += static_cast<char>(~len & 0xff);
    z += static_cast<char>((~len >> 8) & 0xff);
    z.append(raw, pos, len);
    pos += len;
    if (last) break;
  }
  std::uint32_t a = 1, b = 0;
  for (unsigned char c : raw) {
    a = (a + c) % 65521;
    b = (b + a) % 65521;
  }
  put32(z, (b << 16) | a);
  std::string out = "\x89PNG\r\n\x1a\n";
  std::string ihdr;
  put32(ihdr, static_cast<std::uint32_t>(im.width));
  put32(ihdr, static_cast<std::uint32_t>(im.height));
  ihdr += std::string("\x08\x02\x00\x00\x00", 5);  // 8-bit, RGB, deflate, no filter, no interlace
  chunk(out, "IHDR", ihdr);
  chunk(out, "IDAT", z);
  chunk(out, "IEND", "");
  return out;
}

void write_png_file(const std::filesystem::path& path, const ImageRGB8& image) {
  const std::string bytes = encode_png(image);
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw UserError(path.string() + ": cannot write");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw UserError(path.string() + ": write failed");
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace gp::analysis
