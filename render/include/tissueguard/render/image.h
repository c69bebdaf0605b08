#pragma once
// An 8-bit RGBA picture in memory, row 0 at the top (the way PNG and terminals read it).
#include <cstdint>
#include <vector>

namespace tissueguard::render {

struct Rgba {
  std::uint8_t r{0}, g{0}, b{0}, a{255};
  bool operator==(const Rgba& o) const { return r == o.r && g == o.g && b == o.b && a == o.a; }
};

struct Image {
  int width{0};
  int height{0};
  std::vector<std::uint8_t> rgba;  ///< width * height * 4 bytes, row-major, top row first

  Image() = default;
  Image(int w, int h, Rgba fill = {});
  bool empty() const { return width <= 0 || height <= 0; }
  Rgba at(int x, int y) const;
  void set(int x, int y, Rgba c);
  std::uint8_t* row(int y) { return rgba.data() + static_cast<std::size_t>(y) * width * 4; }
  const std::uint8_t* row(int y) const {
    return rgba.data() + static_cast<std::size_t>(y) * width * 4;
  }
};

}  // namespace tissueguard::render
