#pragma once
// PNG files <-> RGB8 images (libpng).
//
// read_png accepts 8- and 16-bit RGB, RGBA, grey, grey+alpha and palette PNGs (with or without
// tRNS) and converts them to tightly packed RGB8: 16-bit samples are reduced to 8 bits, grey is
// replicated to R=G=B, and alpha is dropped (the colour samples are kept as stored, not
// composited). Throws gp::UserError naming the path for a missing, unreadable or corrupt file.
//
// The project's one PNG writer. encode_png gives the file's bytes (8-bit RGB); write_png and
// write_png_gray (8-bit grey, `pixels` tightly packed, width * height bytes) write them through
// core/files.h, so a failed or interrupted write never leaves a partial file at `path`. Throws
// gp::UserError naming the path on failure. All functions are thread-safe for distinct paths.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/image.h"

namespace gp::io {

ImageRGB8 read_png(const std::string& path);
std::vector<std::uint8_t> encode_png(ConstImageView image);
void write_png(const std::string& path, ConstImageView image);
void write_png_gray(const std::string& path, std::span<const std::uint8_t> pixels, int width, int height);

}  // namespace gp::io
