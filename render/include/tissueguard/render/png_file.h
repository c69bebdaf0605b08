#pragma once
// PNG files through libpng: full resolution, top row first, 8-bit RGBA.
#include <map>
#include <string>

#include "tissueguard/render/image.h"

namespace tissueguard::render {

/// Writes `image` to `path`. A non-empty caption is drawn in a strip under the picture
/// (so no pixel of the picture is covered) and stored as the PNG text "Description".
/// The file is written to a temporary and renamed into place when whole; throws
/// io::OutputError naming the path when it cannot be written.
void write_png(const std::string& path, const Image& image, const std::string& caption = {});

struct PngFile {
  Image image;
  std::map<std::string, std::string> text;  ///< tEXt/iTXt chunks, key -> value
};

/// Reads any PNG libpng understands, converted to 8-bit RGBA. Throws FormatError naming
/// the path on a missing or malformed file.
PngFile read_png(const std::string& path);

/// The picture with its caption strip appended (what write_png stores).
Image with_caption(const Image& image, const std::string& caption);

}  // namespace tissueguard::render
