#include "tissueguard/render/png_file.h"

#include <png.h>

#include <algorithm>
#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "cairo_image.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/output.h"

namespace tissueguard::render {

namespace {

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

// libpng reports errors by longjmp; the message is kept here for the exception.
struct ErrorSink {
  char message[256]{};
};

void on_png_error(png_structp png, png_const_charp msg) {
  auto* sink = static_cast<ErrorSink*>(png_get_error_ptr(png));
  if (sink) std::snprintf(sink->message, sizeof sink->message, "%s", msg);
  png_longjmp(png, 1);
}
void on_png_warning(png_structp, png_const_charp) {}

// The write itself, kept free of C++ objects with destructors between setjmp and the end
// (longjmp would skip them).
bool write_rows(std::FILE* f, const Image& img, const char* caption, ErrorSink* sink) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, sink, on_png_error, on_png_warning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_init_io(png, f);
  png_set_IHDR(png, info, static_cast<png_uint_32>(img.width), static_cast<png_uint_32>(img.height),
               8, PNG_COLOR_TYPE_RGBA, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 6);
  png_text text[2];
  std::memset(text, 0, sizeof text);
  text[0].compression = PNG_TEXT_COMPRESSION_NONE;
  text[0].key = const_cast<char*>("Software");
  text[0].text = const_cast<char*>("tissueguard");
  int ntext = 1;
  if (caption && *caption) {
    text[1].compression = PNG_ITXT_COMPRESSION_NONE;  // UTF-8 safe
    text[1].key = const_cast<char*>("Description");
    text[1].text = const_cast<char*>(caption);
    ntext = 2;
  }
  png_set_text(png, info, text, ntext);
  png_write_info(png, info);
  for (int y = 0; y < img.height; ++y) png_write_row(png, img.row(y));
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

namespace {

constexpr const char* kCaptionFont = "monospace";

double advance(cairo_t* cr, const std::string& s) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  return e.x_advance;
}

std::vector<std::string> split(const std::string& s, const std::string& sep) {
  std::vector<std::string> out;
  std::size_t from = 0;
  for (std::size_t at; (at = s.find(sep, from)) != std::string::npos; from = at + sep.size())
    out.push_back(s.substr(from, at - from));
  out.push_back(s.substr(from));
  return out;
}

// Greedy line filling: tokens joined by separators[0]; a token that fits no line on its own
// is broken at the next separator, and at the last level between UTF-8 characters.
void fill_lines(cairo_t* cr, const std::vector<std::string>& tokens, std::size_t level, double max_w,
                std::vector<std::string>& lines, std::string& line) {
  static const char* const kSeparators[] = {"  ", " "};
  const std::string sep = kSeparators[level];
  for (const std::string& t : tokens) {
    if (t.empty()) continue;
    const std::string joined = line.empty() ? t : line + sep + t;
    if (advance(cr, joined) <= max_w) {
      line = joined;
      continue;
    }
    if (!line.empty()) lines.push_back(line);
    line.clear();
    if (advance(cr, t) <= max_w) {
      line = t;
    } else if (level + 1 < std::size(kSeparators)) {
      fill_lines(cr, split(t, kSeparators[level + 1]), level + 1, max_w, lines, line);
    } else {
      for (std::size_t i = 0; i < t.size();) {
        std::size_t n = 1;  // one UTF-8 character: a lead byte and its continuation bytes
        while (i + n < t.size() && (static_cast<unsigned char>(t[i + n]) & 0xC0) == 0x80) ++n;
        const std::string next = line + t.substr(i, n);
        if (!line.empty() && advance(cr, next) > max_w) {
          lines.push_back(line);
          line = t.substr(i, n);
        } else {
          line = next;
        }
        i += n;
      }
    }
  }
}

std::vector<std::string> wrap_with(cairo_t* cr, const std::string& text, double max_w) {
  std::vector<std::string> lines;
  std::string line;
  fill_lines(cr, split(text, "  "), 0, max_w, lines, line);
  if (!line.empty()) lines.push_back(line);
  return lines;
}

}  // namespace

std::vector<std::string> wrap_caption(const std::string& text, double font_px, double max_width_px) {
  cairo_surface_t* s = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, 1, 1);
  cairo_t* cr = cairo_create(s);
  cairo_select_font_face(cr, kCaptionFont, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, font_px);
  std::vector<std::string> lines = wrap_with(cr, text, max_width_px);
  cairo_destroy(cr);
  cairo_surface_destroy(s);
  return lines;
}

Image with_caption(const Image& image, const std::string& caption, const std::vector<KeyEntry>& key) {
  if (caption.empty() && key.empty()) return image;
  const int line_h = std::max(18, image.width / 28);
  const double font_px = line_h * 0.62, margin = line_h * 0.35;
  const std::vector<std::string> lines =
      caption.empty() ? std::vector<std::string>{} : wrap_caption(caption, font_px, image.width - 2 * margin);
  const int rows = static_cast<int>(lines.size()) + (key.empty() ? 0 : 1);
  Image out(image.width, image.height + rows * line_h, Rgba{20, 20, 24, 255});
  std::memcpy(out.rgba.data(), image.rgba.data(), image.rgba.size());
  cairo_surface_t* s = detail::surface_from_image(out);
  cairo_t* cr = cairo_create(s);
  cairo_select_font_face(cr, kCaptionFont, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, font_px);
  double baseline = image.height + line_h * 0.72;
  if (!key.empty()) {
    double x = margin;
    for (const KeyEntry& k : key) {
      cairo_set_source_rgb(cr, k.colour.r, k.colour.g, k.colour.b);
      cairo_rectangle(cr, x, baseline - font_px * 0.75, font_px * 0.8, font_px * 0.8);
      cairo_fill(cr);
      x += font_px * 1.2;
      cairo_set_source_rgb(cr, 0.92, 0.92, 0.92);
      cairo_move_to(cr, x, baseline);
      cairo_show_text(cr, k.label.c_str());
      x += advance(cr, k.label) + font_px * 1.5;
    }
    baseline += line_h;
  }
  cairo_set_source_rgb(cr, 0.92, 0.92, 0.92);
  for (const std::string& l : lines) {
    cairo_move_to(cr, margin, baseline);
    cairo_show_text(cr, l.c_str());
    baseline += line_h;
  }
  cairo_destroy(cr);
  Image result = detail::image_from_surface(s);
  cairo_surface_destroy(s);
  // Keep the picture's own pixels bit-exact (the premultiply round trip could touch alpha < 255).
  std::memcpy(result.rgba.data(), image.rgba.data(), image.rgba.size());
  return result;
}

void write_png(const std::string& path, const Image& image, const std::string& caption,
               const std::vector<KeyEntry>& key) {
  if (image.empty()) throw FormatError(path + ": refusing to write an empty image");
  const Image img = with_caption(image, caption, key);
  io::OutputFile f(path);  // a temporary renamed into place once every byte is on disk
  ErrorSink sink;
  errno = 0;
  if (!write_rows(f.handle(), img, caption.c_str(), &sink)) {
    const int err = errno;  // libpng's "Write Error" says nothing of why
    throw io::OutputError(path + ": PNG write failed: " + sink.message +
                          (err ? std::string(": ") + std::strerror(err) : std::string()));
  }
  f.commit();
}

namespace {

bool read_rows(std::FILE* f, PngFile* out, ErrorSink* sink) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, sink, on_png_error, on_png_warning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_init_io(png, f);
  png_read_info(png, info);
  const png_uint_32 w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  const int type = png_get_color_type(png, info);
  if (png_get_bit_depth(png, info) == 16) png_set_strip_16(png);
  if (type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (type == PNG_COLOR_TYPE_GRAY || type == PNG_COLOR_TYPE_GRAY_ALPHA) png_set_gray_to_rgb(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  if (!(type & PNG_COLOR_MASK_ALPHA) && !png_get_valid(png, info, PNG_INFO_tRNS))
    png_set_filler(png, 0xff, PNG_FILLER_AFTER);
  if (png_get_bit_depth(png, info) < 8) png_set_packing(png);
  png_read_update_info(png, info);
  if (w > 16384 || h > 16384 || png_get_rowbytes(png, info) != w * 4) {
    std::snprintf(sink->message, sizeof sink->message, "unsupported size or layout");
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  out->image = Image(static_cast<int>(w), static_cast<int>(h));
  for (png_uint_32 y = 0; y < h; ++y) png_read_row(png, out->image.row(static_cast<int>(y)), nullptr);
  png_read_end(png, info);
  png_textp text = nullptr;
  int ntext = 0;
  png_get_text(png, info, &text, &ntext);
  for (int i = 0; i < ntext; ++i)
    out->text[text[i].key] = text[i].text ? std::string(text[i].text) : std::string();
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

}  // namespace

PngFile read_png(const std::string& path) {
  File f(std::fopen(path.c_str(), "rb"));
  if (!f) throw FormatError(path + ": cannot open: " + std::strerror(errno));
  unsigned char sig[8];
  if (std::fread(sig, 1, 8, f.get()) != 8 || png_sig_cmp(sig, 0, 8) != 0)
    throw FormatError(path + ": not a PNG file");
  std::rewind(f.get());
  PngFile out;
  ErrorSink sink;
  if (!read_rows(f.get(), &out, &sink)) throw FormatError(path + ": malformed PNG: " + sink.message);
  return out;
}

}  // namespace tissueguard::render
