#pragma once
// Minimal PNG encoder (8-bit RGB, zlib "stored" blocks: valid, uncompressed) used for the
// attention overlays and test fixtures, so gp_analysis needs no image library. Files are
// larger than libpng's; prefer gp::io::write_png for big images once it is available.

#include <filesystem>
#include <string>

#include "core/image.h"

namespace gp::analysis {

std::string encode_png(const ImageRGB8& image);                            // PNG file bytes
void write_png_file(const std::filesystem::path& path, const ImageRGB8& image);  // via temp + rename

}  // namespace gp::analysis
