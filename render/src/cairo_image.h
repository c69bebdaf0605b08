#pragma once
// Private: conversions between Image (RGBA, straight alpha) and cairo's ARGB32 surfaces
// (native-endian 0xAARRGGBB words, premultiplied alpha).
#include <cairo.h>

#include "tissueguard/render/image.h"

namespace tissueguard::render::detail {

cairo_surface_t* surface_from_image(const Image& image);
Image image_from_surface(cairo_surface_t* surface);

}  // namespace tissueguard::render::detail
