#include "cairo_image.h"

#include <cstdint>
#include <cstring>

#include "tissueguard/core/error.h"

namespace tissueguard::render::detail {

cairo_surface_t* surface_from_image(const Image& image) {
  cairo_surface_t* s = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, image.width, image.height);
  if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS)
    throw Error("cairo: cannot create a " + std::to_string(image.width) + "x" +
                std::to_string(image.height) + " surface");
  cairo_surface_flush(s);
  unsigned char* data = cairo_image_surface_get_data(s);
  const int stride = cairo_image_surface_get_stride(s);
  for (int y = 0; y < image.height; ++y) {
    auto* out = reinterpret_cast<std::uint32_t*>(data + static_cast<std::size_t>(y) * stride);
    const std::uint8_t* in = image.row(y);
    for (int x = 0; x < image.width; ++x, in += 4) {
      const std::uint32_t a = in[3];
      const std::uint32_t r = in[0] * a / 255, g = in[1] * a / 255, b = in[2] * a / 255;
      out[x] = (a << 24) | (r << 16) | (g << 8) | b;
    }
  }
  cairo_surface_mark_dirty(s);
  return s;
}

Image image_from_surface(cairo_surface_t* s) {
  cairo_surface_flush(s);
  const int w = cairo_image_surface_get_width(s), h = cairo_image_surface_get_height(s);
  const int stride = cairo_image_surface_get_stride(s);
  const unsigned char* data = cairo_image_surface_get_data(s);
  Image img(w, h);
  for (int y = 0; y < h; ++y) {
    const auto* in = reinterpret_cast<const std::uint32_t*>(data + static_cast<std::size_t>(y) * stride);
    std::uint8_t* out = img.row(y);
    for (int x = 0; x < w; ++x, out += 4) {
      const std::uint32_t v = in[x];
      const std::uint32_t a = v >> 24;
      auto un = [a](std::uint32_t c) {
        return static_cast<std::uint8_t>(a == 0 ? 0 : (c * 255 + a / 2) / a);
      };
      out[0] = un((v >> 16) & 0xff);
      out[1] = un((v >> 8) & 0xff);
      out[2] = un(v & 0xff);
      out[3] = static_cast<std::uint8_t>(a);
    }
  }
  return img;
}

}  // namespace tissueguard::render::detail
