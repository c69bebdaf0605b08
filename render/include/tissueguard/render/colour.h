#pragma once
// A linear RGB colour with components in [0, 1], as the config gives them.
#include <string>
#include <vector>

namespace tissueguard::render {

struct Rgb {
  double r{0}, g{0}, b{0};
};

/// From a 3-vector of the config ([r, g, b] in [0, 1]); a wrong size falls back to grey.
Rgb rgb_from(const std::vector<double>& v);

/// One swatch of a picture's colour key: what a colour in it stands for.
struct KeyEntry {
  std::string label;
  Rgb colour;
};

}  // namespace tissueguard::render
