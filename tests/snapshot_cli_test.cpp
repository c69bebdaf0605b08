// `tissueguard snapshot`: PCD files in, a PNG of the requested size with the goal in red
// and the grasp in blue out; bad input exits 2 naming the file.
#include <doctest/doctest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>

#include "binary_support.h"
#include "tissueguard/render/png_file.h"

namespace fs = std::filesystem;
using namespace tissueguard::render;

namespace {

struct Out {
  int status;
  std::string text;
};

Out run(const std::string& cmd) {
  const auto r = tg_test_support::run_shell(cmd + " 2>&1");
  return {r.status, r.output};
}

// An ascii PCD of a flat 16 x 16 grid, 8 cm square, at height z [m].
void write_grid(const fs::path& path, float z) {
  std::ofstream f(path);
  f << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 256\n"
       "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 256\nDATA ascii\n";
  for (int i = 0; i < 16; ++i)
    for (int j = 0; j < 16; ++j)
      f << -0.04 + 0.08 * i / 15 << " " << -0.04 + 0.08 * j / 15 << " " << z << "\n";
}

}  // namespace

TEST_CASE("tissueguard snapshot renders two PCD clouds and a grasp point to a PNG") {
  const char* bin = std::getenv("TG_BIN");
  if (!bin || !fs::exists(bin)) {
    MESSAGE("skipped: TG_BIN not built");
    return;
  }
  const fs::path d = fs::temp_directory_path() / ("tg_snapshot_cli_" + std::to_string(::getpid()));
  fs::create_directories(d);
  write_grid(d / "cur.pcd", 0.02f);
  write_grid(d / "goal.pcd", 0.05f);  // 3 cm higher: seen from above it hides nothing of red
  const fs::path out = d / "snap.png";
  const Out r = run(std::string(bin) + " snapshot --current " + (d / "cur.pcd").string() +
                    " --goal " + (d / "goal.pcd").string() +
                    " --grasp 0,0,0.06 --width 320 --height 240 --out " + out.string());
  INFO(r.text);
  REQUIRE(r.status == 0);
  const PngFile png = read_png(out.string());
  // 320 x 240 plus the strip: lines of max(18, 320 / 28) = 18 px, the colour key and the
  // caption wrapped to the width.
  CHECK(png.image.width == 320);
  const std::string caption = png.text.at("Description");
  CHECK(caption.find("goal.pcd") != std::string::npos);
  const auto lines = wrap_caption(caption, 18 * 0.62, 320 - 2 * 18 * 0.35);
  CHECK(lines.size() >= 2);  // the temporary paths do not fit on one line
  CHECK(png.image.height == 240 + 18 * (1 + static_cast<int>(lines.size())));
  int red = 0, blue = 0;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) {
      const Rgba c = png.image.at(x, y);
      if (c.r > 180 && c.g < 80 && c.b < 80) ++red;
      if (c.b > 180 && c.r < 80 && c.g < 150) ++blue;
    }
  CHECK(red > 200);
  CHECK(blue > 20);
}

TEST_CASE("tissueguard snapshot names a missing cloud file and exits 2") {
  const char* bin = std::getenv("TG_BIN");
  if (!bin || !fs::exists(bin)) return;
  const Out r =
      run(std::string(bin) +
          " snapshot --current /nonexistent/a.pcd --goal /nonexistent/b.pcd --out /tmp/x.png");
  CHECK(r.status == 2);
  CHECK(r.text.find("/nonexistent/a.pcd") != std::string::npos);
}
