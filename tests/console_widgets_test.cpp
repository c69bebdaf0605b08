// The console's text widgets without a terminal: braille/ASCII plots, the big-letter
// banner, the chafa cell conversion.
#include <doctest/doctest.h>

#include <algorithm>

#include "tissueguard/ui/console_banner.h"
#include "tissueguard/ui/console_image.h"
#include "tissueguard/ui/console_plot.h"

using namespace tissueguard::ui;

TEST_CASE("the ASCII plot puts the threshold on the row its value maps to") {
  // Values 0..1 and a threshold at 0.5 on 5 rows: range [0, 1] padded by 8 % to
  // [-0.08, 1.08]; 0.5 sits at (1.08 - 0.5) / 1.16 * 4 = 2.0 -> row 2 (the middle).
  TextPlotInput in;
  in.values = {0.0, 0.25, 0.5, 0.75, 1.0};
  in.threshold = 0.5;
  in.min_steps = 5;
  const TextPlot p = draw_text_plot(in, 5, 5, false);
  REQUIRE(p.rows == 5);
  int threshold_row = -1;
  for (int r = 0; r < 5; ++r)
    if (std::count(p.ink[r].begin(), p.ink[r].end(), CellInk::kThreshold) >= 3) threshold_row = r;
  CHECK(threshold_row == 2);
  // The series rises left to right: its first point is on the bottom row, its last on top.
  CHECK(p.ink[4][0] == CellInk::kSeries);
  CHECK(p.ink[0][4] == CellInk::kSeries);
  CHECK(p.text[0][4] == U'*');
  CHECK(p.text[2][0] == U'-');
}

TEST_CASE("the braille plot packs two by four dots a cell") {
  // Two points on 1 x 1 cells (2 x 4 dots): step 1 at value 0 -> dot (0, 3) bottom left
  // (bit 0x40); step 2 at value 1 -> dot (1, 0) top right (bit 0x08); the line between them
  // lights (0, 2)/(1, 1) or similar, so at least those two bits are set.
  TextPlotInput in;
  in.values = {0.0, 1.0};
  in.min_steps = 2;
  const TextPlot p = draw_text_plot(in, 1, 1, true);
  const char32_t c = p.text[0][0];
  CHECK(c >= 0x2800);
  CHECK(c <= 0x28ff);
  CHECK(((c - 0x2800) & 0x40) != 0);
  CHECK(((c - 0x2800) & 0x08) != 0);
  CHECK(p.ink[0][0] == CellInk::kSeries);
}

TEST_CASE("the plot shows the most recent steps when there are more than fit") {
  TextPlotInput in;
  in.values.assign(100, 0.0);
  in.values.back() = 5.0;
  const TextPlot p = draw_text_plot(in, 10, 4, true);  // 20 dot columns
  CHECK(p.last_step == 100);
  CHECK(p.first_step == 81);
  // The spike is at the right edge, on the top row.
  CHECK(p.ink[0][9] == CellInk::kSeries);
}

TEST_CASE("request marks are drawn where the series is not") {
  TextPlotInput in;
  in.values = {0, 0, 0, 0, 0};
  in.marks = {3};
  in.min_steps = 5;
  const TextPlot p = draw_text_plot(in, 5, 3, false);
  // Step 3 of 1..5 is column 2; the series is flat on the middle row (range padded).
  CHECK(p.ink[0][2] == CellInk::kMark);
  CHECK(p.ink[1][2] == CellInk::kSeries);
}

TEST_CASE("the banner font spells words three dots wide with a gap") {
  const auto d = banner_dots("HI");
  REQUIRE(d.size() == 5);
  CHECK(d[0] == "#.#.###");
  CHECK(d[2] == "###..#.");
  CHECK(d[4] == "#.#.###");
  CHECK(banner_width("AUTONOMOUS") == 39);  // fits a 40-column half screen
  const auto rows = banner_rows("HI", true);
  REQUIRE(rows.size() == 3);
  // H's top two dot rows are "#.#" / "#.#": full blocks, blank in the middle.
  CHECK(rows[0][0] == U'\u2588');
  CHECK(rows[0][1] == U' ');
  // The fifth dot row is alone in the third text row: upper half blocks.
  CHECK(rows[2][0] == U'\u2580');
  const auto plain = banner_rows("HI", false);
  REQUIRE(plain.size() == 5);
  CHECK(plain[0][0] == U'#');
}

TEST_CASE("chafa turns a two-colour picture into cells of those colours") {
  // Left half pure red, right half pure blue: in 240-colour mode the left cells must be
  // xterm red (196 = 16 + 36*5) and the right cells xterm blue (21 = 16 + 5).
  tissueguard::render::Image img(160, 80);
  for (int y = 0; y < 80; ++y)
    for (int x = 0; x < 160; ++x)
      img.set(x, y, x < 80 ? tissueguard::render::Rgba{255, 0, 0, 255} : tissueguard::render::Rgba{0, 0, 255, 255});
  ImageToCells conv(CellStyle{CellColours::k240, true, 0.4});
  const CellGrid g = conv.convert(img, 20, 5);
  REQUIRE(g.cols == 20);
  REQUIRE(g.rows == 5);
  auto colour_of = [](const Cell& c) { return c.ch == U' ' ? c.bg : (c.ch == U'\u2588' ? c.fg : c.bg); };
  CHECK(colour_of(g.at(2, 2)) == 196);
  CHECK(colour_of(g.at(17, 2)) == 21);
}

TEST_CASE("without Unicode the cells are spaces in the background colour") {
  tissueguard::render::Image img(80, 40, tissueguard::render::Rgba{0, 255, 0, 255});
  ImageToCells conv(CellStyle{CellColours::k8, false, 0.4});
  const CellGrid g = conv.convert(img, 10, 4);
  for (const Cell& c : g.cells) {
    CHECK(c.ch == U' ');
    CHECK(c.bg == 2);  // ANSI green
  }
}

TEST_CASE("the render size follows the cell area's shape") {
  int w = 0, h = 0;
  pixels_for_cells(40, 20, 640, 480, w, h);
  CHECK(w == 320);  // 8 px a column
  CHECK(h == 320);  // 16 px a row
  pixels_for_cells(200, 60, 640, 480, w, h);  // 1600 x 960 scaled by 0.4 to fit 640 wide
  CHECK(w == 640);
  CHECK(h == 384);
}

TEST_CASE("a view drawn two pixels a cell shows each pixel pair exactly") {
  // 4 x 4 cells from a 4 x 8 picture: top pixel of every cell red, bottom pixel blue.
  tissueguard::render::Image img(4, 8);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 4; ++x)
      img.set(x, y, y % 2 == 0 ? tissueguard::render::Rgba{255, 0, 0, 255} : tissueguard::render::Rgba{0, 0, 255, 255});
  CellStyle style{CellColours::k240, true, 0.4};
  style.pixel_cells = true;
  ImageToCells conv(style);
  const CellGrid g = conv.convert(img, 4, 4);
  for (const Cell& c : g.cells) {
    // An upper half block, red (xterm 196) on blue (21).
    CHECK(c.ch == U'\u2580');
    CHECK(c.fg == 196);
    CHECK(c.bg == 21);
  }
  // Without Unicode one colour a cell: the brighter pixel of the pair, not a mix (green over
  // a dark background stays green).
  tissueguard::render::Image green(4, 8, tissueguard::render::Rgba{15, 15, 20, 255});
  for (int x = 0; x < 4; ++x)
    for (int y = 0; y < 8; y += 2) green.set(x, y, tissueguard::render::Rgba{0, 200, 0, 255});
  CellStyle plain{CellColours::k8, false, 0.4};
  plain.pixel_cells = true;
  for (const Cell& c : ImageToCells(plain).convert(green, 4, 4).cells) {
    CHECK(c.ch == U' ');
    CHECK(c.bg == 2);
  }
}

TEST_CASE("small views and views without Unicode are drawn two pixels a cell, colourless ones never") {
  const CellStyle unicode{CellColours::k240, true, 0.4};
  CHECK(use_pixel_cells(40, 18, unicode));     // an 80x24 terminal's view
  CHECK(!use_pixel_cells(115, 58, unicode));   // a 230x60 terminal's view
  CHECK(use_pixel_cells(115, 58, CellStyle{CellColours::k8, false, 0.4}));
  CHECK(!use_pixel_cells(40, 18, CellStyle{CellColours::kNone, false, 0.4}));
}
