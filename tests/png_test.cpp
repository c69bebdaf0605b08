// PNG round trips through libpng: pixels, size, orientation and the caption.
#include <doctest/doctest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "tissueguard/core/error.h"
#include "tissueguard/io/output.h"
#include "tissueguard/render/png_file.h"

using namespace tissueguard::render;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
  fs::path d = fs::temp_directory_path() / ("tg_png_test_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

// A picture whose every pixel is distinct and whose top row differs from its bottom row,
// so a flip, a transpose or a channel swap all show.
Image pattern(int w, int h) {
  Image img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img.set(x, y, Rgba{static_cast<std::uint8_t>(x * 7 % 256), static_cast<std::uint8_t>(y * 13 % 256),
                         static_cast<std::uint8_t>((x + y) % 256), static_cast<std::uint8_t>(255 - (x % 3))});
  return img;
}

}  // namespace

TEST_CASE("a PNG written without a caption reads back bit for bit") {
  const fs::path path = temp_dir() / "plain.png";
  const Image img = pattern(37, 23);
  write_png(path.string(), img);
  const PngFile back = read_png(path.string());
  REQUIRE(back.image.width == 37);
  REQUIRE(back.image.height == 23);
  CHECK(back.image.rgba == img.rgba);
  // Top-left stays top-left: (0, 0) is (0, 0, 0, 255); (36, 22) is (252, 30, 58, 255).
  CHECK(back.image.at(0, 0) == Rgba{0, 0, 0, 255});
  CHECK(back.image.at(36, 22) == Rgba{252, 30, 58, 255});
  CHECK(back.text.at("Software") == "tissueguard");
  CHECK(back.text.count("Description") == 0);
}

TEST_CASE("a caption adds a strip under the picture and is stored as text") {
  const fs::path path = temp_dir() / "caption.png";
  const Image img = pattern(640, 40);
  const std::string caption = "t 12.3 s  step 4  REQUESTED";
  write_png(path.string(), img, caption);
  const PngFile back = read_png(path.string());
  // Strip height: max(18, 640 / 28) = 22 px.
  REQUIRE(back.image.width == 640);
  REQUIRE(back.image.height == 40 + 22);
  // The picture itself is untouched.
  CHECK(std::equal(img.rgba.begin(), img.rgba.end(), back.image.rgba.begin()));
  CHECK(back.text.at("Description") == caption);
  // The strip holds text: some light pixels on the dark strip.
  int light = 0;
  for (int y = 40; y < back.image.height; ++y)
    for (int x = 0; x < back.image.width; ++x)
      if (back.image.at(x, y).r > 150) ++light;
  CHECK(light > 50);
}

TEST_CASE("a long caption wraps to the picture's width at its field breaks and keeps every word") {
  const std::string caption =
      "t 32.7 s  step 1  DONE  backend simulated PSM + depth camera, Bullet FEM "
      "(config/scenarios/suboptimal_grasp.yaml, trial 3001)  scenario "
      "/a/very/long/path/without/any/space/in/it/that/is/wider/than/the/picture/scenario.yaml";
  const double font = 22 * 0.62, width = 640 - 2 * 22 * 0.35;
  const std::vector<std::string> lines = wrap_caption(caption, font, width);
  REQUIRE(lines.size() >= 3);
  CHECK(lines.front() == "t 32.7 s  step 1  DONE");  // the next field does not fit beside it
  std::string words, joined;
  for (char c : caption)
    if (c != ' ') words += c;
  for (const auto& l : lines) {
    CHECK(wrap_caption(l, font, width).size() == 1);  // each line fits on its own
    for (char c : l)
      if (c != ' ') joined += c;
  }
  CHECK(joined == words);

  const fs::path path = temp_dir() / "long-caption.png";
  write_png(path.string(), pattern(640, 40), caption);
  const PngFile back = read_png(path.string());
  CHECK(back.image.height == 40 + 22 * static_cast<int>(lines.size()));
  CHECK(back.text.at("Description") == caption);  // stored whole
  // Nothing is drawn past the right margin.
  int light = 0;
  for (int y = 40; y < back.image.height; ++y)
    for (int x = 640 - 5; x < 640; ++x)
      if (back.image.at(x, y).r > 150) ++light;
  CHECK(light == 0);
}

TEST_CASE("a colour key adds a line of swatches in the key's colours") {
  const fs::path path = temp_dir() / "key.png";
  write_png(path.string(), pattern(640, 40), "caption", {{"goal", {0.9, 0.15, 0.1}}, {"grasp point", {0.15, 0.35, 1.0}}});
  const PngFile back = read_png(path.string());
  REQUIRE(back.image.height == 40 + 2 * 22);
  int red = 0, blue = 0;
  for (int y = 40; y < 40 + 22; ++y)
    for (int x = 0; x < 640; ++x) {
      const Rgba c = back.image.at(x, y);
      red += c.r > 200 && c.g < 60 && c.b < 60;
      blue += c.b > 200 && c.r < 60;
    }
  CHECK(red > 20);
  CHECK(blue > 20);
  CHECK(back.text.at("Description") == "caption");
}

TEST_CASE("reading a file that is not a PNG throws a FormatError naming it") {
  const fs::path path = temp_dir() / "not.png";
  std::ofstream(path) << "hello";
  CHECK_THROWS_AS(read_png(path.string()), tissueguard::FormatError);
  try {
    read_png(path.string());
  } catch (const tissueguard::FormatError& e) {
    CHECK(std::string(e.what()).find(path.string()) != std::string::npos);
  }
  CHECK_THROWS_AS(read_png((temp_dir() / "missing.png").string()), tissueguard::FormatError);
}

TEST_CASE("a write that fails throws an OutputError naming the file and leaves no half file") {
  CHECK_THROWS_AS(write_png("/nonexistent-dir-tg/x.png", pattern(4, 4)),
                  tissueguard::io::OutputError);
  // A full disk: /dev/full takes the open and fails every write.
  try {
    write_png("/dev/full", pattern(64, 64), "caption");
    FAIL("no error on a full disk");
  } catch (const tissueguard::io::OutputError& e) {
    CHECK(std::string(e.what()).find("/dev/full") != std::string::npos);
  }
  // An earlier picture survives a write that fails (the new one goes to a temporary first),
  // and no temporary is left behind.
  const auto dir = temp_dir() / "kept";
  fs::create_directories(dir);
  const std::string path = (dir / "kept.png").string();
  write_png(path, pattern(8, 8));
  const auto before = read_png(path).image.rgba;
  CHECK_THROWS_AS(write_png(path, Image()), tissueguard::FormatError);  // refused, nothing written
  CHECK(read_png(path).image.rgba == before);
  CHECK(std::distance(fs::directory_iterator(dir), fs::directory_iterator()) == 1);
}
