#pragma once
// PNG files <-> RGB8 images (libpng).
//
// read_png accepts 8- and 16-bit RGB, RGBA, grey, grey+alpha and palette PNGs (with or without
// tRNS) and converts them to tightly packed RGB8: 16-bit samples are reduced to 8 bits, grey is
// replicated to R=G=B, and alpha is dropped (the colour samples are kept as stored, not
// composited). Throws gp::UserError naming the path for a missing, unreadable or corrupt file.
//
// write_png writes 8-bit RGB, to `path + ".tmp-<pid>"` first and then renames it onto `path`,
// so a failed or interrupted write never leaves a partial file at `path`. Throws gp::UserError
// naming the path on failure. Both functions are thread-safe for distinct paths.

#include <string>

#include "core/image.h"

namespace gp::io {

ImageRGB8 read_png(const std::string& path);
void write_png(const std::string& path, ConstImageView image);

}  // namespace gp::io
