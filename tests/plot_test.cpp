// The cairo plot writer: valid PNGs of the requested size, lines where the data put them.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <unistd.h>

#include "tissueguard/render/figures.h"
#include "tissueguard/render/png_file.h"

using namespace tissueguard::render;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
  fs::path d = fs::temp_directory_path() / ("tg_plot_test_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

bool reddish(Rgba c) { return c.r > 180 && c.g < 80 && c.b < 80; }

}  // namespace

TEST_CASE("nice_ticks gives round steps covering the range") {
  // [0, 1] in about 5 steps: raw step 0.2 -> 0.2: 0, 0.2, ..., 1.0.
  const auto t = nice_ticks(0.0, 1.0, 5);
  REQUIRE(t.size() == 6);
  CHECK(t.front() == doctest::Approx(0.0));
  CHECK(t[1] == doctest::Approx(0.2));
  CHECK(t.back() == doctest::Approx(1.0));
  // [-0.31, 0.05] in about 4: raw 0.09 -> 0.1: -0.3, -0.2, -0.1, 0.0.
  const auto u = nice_ticks(-0.31, 0.05, 4);
  REQUIRE(u.size() == 4);
  CHECK(u.front() == doctest::Approx(-0.3));
  CHECK(u.back() == doctest::Approx(0.0));
}

TEST_CASE("a threshold line is drawn on the pixel row its value maps to") {
  Figure f;
  Panel p;
  p.y_range = std::make_pair(0.0, 1.0);
  p.x_range = std::make_pair(0.0, 10.0);
  p.hlines.push_back({0.25, "", {1, 0, 0}, false});
  p.legend = false;
  p.grid = false;
  f.panels.push_back(p);
  const Image img = draw_figure(f, 400, 300);
  REQUIRE(img.width == 400);
  REQUIRE(img.height == 300);
  const PlotArea a = layout_figure(f, 400, 300).at(0);
  // y = 0.25 sits a quarter of the way up the plot area: y1 - 0.25 (y1 - y0).
  const int row = static_cast<int>(std::round(a.y1 - 0.25 * (a.y1 - a.y0)));
  const int mid = static_cast<int>((a.x0 + a.x1) / 2);
  bool found = false;
  for (int y = row - 1; y <= row + 1; ++y) found = found || reddish(img.at(mid, y));
  CHECK(found);
  // Nowhere else in that column is red (e.g. not mirrored at 0.75).
  const int mirrored = static_cast<int>(std::round(a.y1 - 0.75 * (a.y1 - a.y0)));
  CHECK_FALSE(reddish(img.at(mid, mirrored)));
}

TEST_CASE("the episode figure is a valid PNG of the requested size with its marks") {
  EpisodeSeries e;
  e.title = "episode";
  e.var_position_mm2 = {4.0, 3.0, 2.9, 2.95, 3.1};
  e.var_rotation_rad = {0.5, 0.4, 0.39, 0.41, 0.45};
  e.slope_position_mm2 = {-1.0, -0.1, 0.05, 0.15};
  e.slope_rotation_rad = {-0.1, -0.01, 0.02, 0.04};
  e.position_threshold_mm2 = -0.31;
  e.rotation_threshold_rad = -0.487;
  e.request_steps = {2};
  e.handover_steps = {3};
  const Figure f = episode_figure(e);
  REQUIRE(f.panels.size() == 4);
  CHECK(f.panels[2].hlines.at(0).y == doctest::Approx(-0.31));
  CHECK(f.panels[0].vlines.size() == 2);
  const fs::path path = temp_dir() / "episode.png";
  write_figure_png(f, 900, 600, path.string());
  const PngFile back = read_png(path.string());
  CHECK(back.image.width == 900);
  CHECK(back.image.height == 600);
  // Not blank: both white background and dark ink are present.
  int white = 0, ink = 0;
  for (int y = 0; y < 600; y += 3)
    for (int x = 0; x < 900; x += 3) {
      const Rgba c = back.image.at(x, y);
      if (c.r > 250 && c.g > 250 && c.b > 250) ++white;
      if (c.r < 100 && c.g < 100 && c.b < 100) ++ink;
    }
  CHECK(white > 10000);
  CHECK(ink > 100);
}

TEST_CASE("the evaluation figures carry their numbers") {
  const Figure t = threshold_sweep_figure({-1, -0.5, 0}, {0.9, 0.5, 0.1}, {0.0, 0.2, 0.7}, -0.31, "u_p");
  REQUIRE(t.panels.size() == 1);
  CHECK(t.panels[0].series.size() == 2);
  CHECK(t.panels[0].vlines.at(0).x == doctest::Approx(-0.31));
  const Figure d = distribution_figure({0, 0.1, 0.2, 0.3}, {0.8, 0.9}, 1.234, "Var(p)", 4);
  CHECK(d.title.find("KL = 1.234") != std::string::npos);
  // Bins on [0, 0.9] of width 0.225: success fills bins 0 (0, 0.1, 0.2) and 1 (0.3):
  // densities 3 / (4 * 0.225) = 3.333 and 1 / (4 * 0.225) = 1.111.
  CHECK(d.panels[0].bars[0].heights[0] == doctest::Approx(3.3333).epsilon(1e-3));
  CHECK(d.panels[0].bars[0].heights[1] == doctest::Approx(1.1111).epsilon(1e-3));
  CHECK(d.panels[0].bars[1].heights[3] == doctest::Approx(2.0 / (2 * 0.225)).epsilon(1e-3));
  const Figure r = roc_figure({{"ensemble", {0, 0.5, 1}, {0, 1, 1}}}, "ROC");
  // Trapezoids: 0.5 * (0 + 1) / 2 + 0.5 * (1 + 1) / 2 = 0.75.
  CHECK(r.panels[0].series.at(1).label.find("AUC 0.750") != std::string::npos);
  const fs::path path = temp_dir() / "roc.png";
  write_figure_png(r, 500, 500, path.string());
  CHECK(read_png(path.string()).image.width == 500);
}

TEST_CASE("a title wider than the figure is fitted inside it") {
  Figure f;
  f.title = std::string(400, 'W');
  f.panels.push_back(Panel{});
  const Image img = draw_figure(f, 600, 400);
  // The title row: ink somewhere, none in the outermost columns.
  int ink = 0, edge = 0;
  for (int y = 0; y < 22; ++y)
    for (int x = 0; x < 600; ++x) {
      const bool dark = img.at(x, y).r < 128;
      ink += dark;
      if (dark && (x < 3 || x >= 597)) ++edge;
    }
  CHECK(ink > 100);
  CHECK(edge == 0);
}

TEST_CASE("the legend goes to the corner where it covers no data") {
  // Data along the top edge on both sides: the legend must go to the bottom.
  Panel p;
  p.series.push_back({"a legend label of some width", {0, 1, 2, 3, 4}, {9.8, 9.8, 0, 9.8, 9.8}, {0.1, 0.3, 0.8}, 2.0, false, false});
  p.y_range = std::make_pair(0.0, 10.0);
  p.legend = true;
  Figure f;
  f.panels.push_back(p);
  const int w = 500, h = 400;
  const Image img = draw_figure(f, w, h);
  const PlotArea a = layout_figure(f, w, h).at(0);
  // The legend's label is the only dark neutral ink inside the plotting area.
  auto text_in = [&](int y0, int y1) {
    int n = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = static_cast<int>(a.x0) + 2; x < static_cast<int>(a.x1) - 2; ++x) {
        const Rgba c = img.at(x, y);
        n += c.r < 90 && c.g < 90 && c.b < 90;
      }
    return n;
  };
  CHECK(text_in(static_cast<int>(a.y1) - 30, static_cast<int>(a.y1) - 2) > 40);
  CHECK(text_in(static_cast<int>(a.y0) + 2, static_cast<int>(a.y0) + 30) == 0);
}

TEST_CASE("a figure of impossible size is refused") {
  CHECK_THROWS(draw_figure(Figure{}, 0, 100));
}
