#include "tissueguard/ui/console_image.h"

#include <chafa.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>

namespace tissueguard::ui {

namespace {

struct Rgb8 {
  int r, g, b;
};

int distance2(const Rgb8& a, const Rgb8& b) {
  const int dr = a.r - b.r, dg = a.g - b.g, db = a.b - b.b;
  return dr * dr + dg * dg + db * db;
}

// The nearest palette entry: xterm's 6x6x6 cube and grey ramp (16..255) or the eight ANSI
// colours as xterm shows them (0..7).
int nearest_index(const Rgb8& c, CellColours colours) {
  if (colours == CellColours::k8) {
    static const Rgb8 ansi[8] = {{0, 0, 0},     {205, 0, 0},   {0, 205, 0},   {205, 205, 0},
                                 {0, 0, 238},   {205, 0, 205}, {0, 205, 205}, {229, 229, 229}};
    int best = 0;
    for (int i = 1; i < 8; ++i)
      if (distance2(c, ansi[i]) < distance2(c, ansi[best])) best = i;
    return best;
  }
  static const int level[6] = {0, 95, 135, 175, 215, 255};
  auto step = [](int v) {
    int best = 0;
    for (int i = 1; i < 6; ++i)
      if (std::abs(v - level[i]) < std::abs(v - level[best])) best = i;
    return best;
  };
  const int ri = step(c.r), gi = step(c.g), bi = step(c.b);
  const int cube = 16 + 36 * ri + 6 * gi + bi;
  const int grey_step = std::clamp((((c.r + c.g + c.b) / 3) - 8 + 5) / 10, 0, 23);
  const int grey = 8 + 10 * grey_step;
  return distance2(c, {level[ri], level[gi], level[bi]}) <= distance2(c, {grey, grey, grey})
             ? cube
             : 232 + grey_step;
}

// The mean colour of the source pixels that fall into target pixel (x, y) of a w x h grid.
Rgb8 box_mean(const render::Image& img, int x, int y, int w, int h) {
  const int x0 = x * img.width / w, x1 = std::max(x0 + 1, (x + 1) * img.width / w);
  const int y0 = y * img.height / h, y1 = std::max(y0 + 1, (y + 1) * img.height / h);
  long r = 0, g = 0, b = 0, n = 0;
  for (int yy = y0; yy < y1 && yy < img.height; ++yy)
    for (int xx = x0; xx < x1 && xx < img.width; ++xx) {
      const std::uint8_t* p = &img.rgba[(static_cast<std::size_t>(yy) * img.width + xx) * 4];
      r += p[0];
      g += p[1];
      b += p[2];
      ++n;
    }
  if (n == 0) return {0, 0, 0};
  return {static_cast<int>(r / n), static_cast<int>(g / n), static_cast<int>(b / n)};
}

// Two pixels a cell, without chafa (whose scaling would blend neighbouring pixels): an
// upper half block in the top pixel's colour over the bottom pixel's, or without Unicode a
// space in the colour of the brighter of the two.
void pixel_cells(const render::Image& img, const CellStyle& style, CellGrid& grid) {
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.cols; ++c) {
      Cell& cell = grid.cells[static_cast<std::size_t>(r) * grid.cols + c];
      const Rgb8 top = box_mean(img, c, 2 * r, grid.cols, 2 * grid.rows);
      const Rgb8 bottom = box_mean(img, c, 2 * r + 1, grid.cols, 2 * grid.rows);
      if (style.unicode) {
        cell.fg = nearest_index(top, style.colours);
        cell.bg = nearest_index(bottom, style.colours);
        cell.ch = cell.fg == cell.bg ? U' ' : U'\u2580';  // one colour: a plain space
      } else {
        // One colour for both: the pixel that stands out more from a dark background, so
        // that an edge shows the object's colour rather than a mix that is neither's.
        cell.ch = U' ';
        const Rgb8 dark{0, 0, 0};
        cell.bg = nearest_index(distance2(top, dark) >= distance2(bottom, dark) ? top : bottom, style.colours);
      }
    }
}

}  // namespace

struct ImageToCells::Impl {
  ChafaSymbolMap* symbols{nullptr};
  ChafaCanvasConfig* config{nullptr};
  ChafaCanvas* canvas{nullptr};
  int cols{0}, rows{0};
  ~Impl() {
    if (canvas) chafa_canvas_unref(canvas);
    if (config) chafa_canvas_config_unref(config);
    if (symbols) chafa_symbol_map_unref(symbols);
  }
};

ImageToCells::ImageToCells(CellStyle style) : style_(style), impl_(std::make_unique<Impl>()) {
  impl_->symbols = chafa_symbol_map_new();
  if (style_.unicode && style_.colours != CellColours::kNone) {
    chafa_symbol_map_add_by_tags(impl_->symbols,
                                 static_cast<ChafaSymbolTags>(CHAFA_SYMBOL_TAG_BLOCK |
                                                              CHAFA_SYMBOL_TAG_HALF |
                                                              CHAFA_SYMBOL_TAG_SPACE));
    // Wide or ambiguous-width symbols would break the cell grid.
    chafa_symbol_map_remove_by_tags(impl_->symbols, static_cast<ChafaSymbolTags>(
                                                        CHAFA_SYMBOL_TAG_WIDE | CHAFA_SYMBOL_TAG_AMBIGUOUS));
  } else if (style_.colours == CellColours::kNone) {
    // No colour at all: ASCII shapes and density characters.
    chafa_symbol_map_add_by_tags(impl_->symbols, static_cast<ChafaSymbolTags>(CHAFA_SYMBOL_TAG_ASCII));
  } else {
    chafa_symbol_map_add_by_tags(impl_->symbols, CHAFA_SYMBOL_TAG_SPACE);
  }
}

ImageToCells::~ImageToCells() = default;

CellGrid ImageToCells::convert(const render::Image& image, int cols, int rows) {
  CellGrid grid;
  grid.cols = std::max(1, cols);
  grid.rows = std::max(1, rows);
  grid.cells.assign(static_cast<std::size_t>(grid.cols) * grid.rows, Cell{});
  if (image.empty()) return grid;
  if (style_.pixel_cells && style_.colours != CellColours::kNone) {
    pixel_cells(image, style_, grid);
    return grid;
  }
  if (!impl_->canvas || impl_->cols != grid.cols || impl_->rows != grid.rows) {
    if (impl_->canvas) chafa_canvas_unref(impl_->canvas);
    if (impl_->config) chafa_canvas_config_unref(impl_->config);
    impl_->config = chafa_canvas_config_new();
    chafa_canvas_config_set_geometry(impl_->config, grid.cols, grid.rows);
    switch (style_.colours) {
      case CellColours::k240:
        chafa_canvas_config_set_canvas_mode(impl_->config, CHAFA_CANVAS_MODE_INDEXED_240);
        break;
      case CellColours::k8:
        chafa_canvas_config_set_canvas_mode(impl_->config, CHAFA_CANVAS_MODE_INDEXED_8);
        break;
      case CellColours::kNone:
        chafa_canvas_config_set_canvas_mode(impl_->config, CHAFA_CANVAS_MODE_FGBG);
        break;
    }
    chafa_canvas_config_set_symbol_map(impl_->config, impl_->symbols);
    // Large views cost chafa most: above ~2500 cells a lower effort keeps the frame
    // within its budget, and the cells are small enough that the loss does not show.
    const double wf = grid.cols * grid.rows > 2500 ? std::min(style_.work_factor, 0.2) : style_.work_factor;
    chafa_canvas_config_set_work_factor(impl_->config, static_cast<gfloat>(wf));
    impl_->canvas = chafa_canvas_new(impl_->config);
    impl_->cols = grid.cols;
    impl_->rows = grid.rows;
  }
  chafa_canvas_draw_all_pixels(impl_->canvas, CHAFA_PIXEL_RGBA8_UNASSOCIATED, image.rgba.data(),
                               image.width, image.height, image.width * 4);
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.cols; ++c) {
      Cell& cell = grid.cells[static_cast<std::size_t>(r) * grid.cols + c];
      cell.ch = static_cast<char32_t>(chafa_canvas_get_char_at(impl_->canvas, c, r));
      if (style_.colours == CellColours::kNone) continue;
      gint fg = -1, bg = -1;
      chafa_canvas_get_raw_colors_at(impl_->canvas, c, r, &fg, &bg);
      cell.fg = fg;
      cell.bg = bg;
      if (!style_.unicode) {
        // Background cells only: a space in the background colour.
        cell.ch = U' ';
      }
    }
  return grid;
}

bool use_pixel_cells(int cols, int rows, const CellStyle& style) {
  if (style.colours == CellColours::kNone) return false;
  return !style.unicode || cols * rows < 6000;
}

void pixels_for_cells(int cols, int rows, int max_width, int max_height, int& width, int& height) {
  // Eight pixels per column and sixteen per row keep chafa's sampling above its cell grid.
  double w = std::max(1, cols) * 8.0, h = std::max(1, rows) * 16.0;
  const double scale = std::min({1.0, max_width / w, max_height / h});
  width = std::max(8, static_cast<int>(w * scale));
  height = std::max(8, static_cast<int>(h * scale));
}

}  // namespace tissueguard::ui
