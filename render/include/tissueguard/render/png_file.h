#pragma once
// PNG files through libpng: full resolution, top row first, 8-bit RGBA.
#include <map>
#include <string>
#include <vector>

#include "tissueguard/render/colour.h"
#include "tissueguard/render/image.h"

namespace tissueguard::render {

/// Writes `image` to `path`. A non-empty caption or colour key is drawn in a strip under
/// the picture (so no pixel of the picture is covered): the key's swatches on the first
/// line, then the caption, wrapped to the picture's width (at its two-space field breaks
/// first). The caption is also stored whole as the PNG text "Description". The file is
/// written to a temporary and renamed into place when whole; throws io::OutputError
/// naming the path when it cannot be written.
void write_png(const std::string& path, const Image& image, const std::string& caption = {},
               const std::vector<KeyEntry>& key = {});

struct PngFile {
  Image image;
  std::map<std::string, std::string> text;  ///< tEXt/iTXt chunks, key -> value
};

/// Reads any PNG libpng understands, converted to 8-bit RGBA. Throws FormatError naming
/// the path on a missing or malformed file.
PngFile read_png(const std::string& path);

/// The picture with its caption strip appended (what write_png stores).
Image with_caption(const Image& image, const std::string& caption, const std::vector<KeyEntry>& key = {});

/// `text` broken into lines no wider than `max_width_px` at `font_px` in the caption's
/// monospace font: at two-space field breaks where a field fits, else at spaces, else
/// between characters (never inside a UTF-8 sequence). Every character is kept.
std::vector<std::string> wrap_caption(const std::string& text, double font_px, double max_width_px);

}  // namespace tissueguard::render
