#include "tissueguard/ui/console_image.h"

#include <chafa.h>

#include <algorithm>
#include <cmath>

namespace tissueguard::ui {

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

void pixels_for_cells(int cols, int rows, int max_width, int max_height, int& width, int& height) {
  // Eight pixels per column and sixteen per row keep chafa's sampling above its cell grid.
  double w = std::max(1, cols) * 8.0, h = std::max(1, rows) * 16.0;
  const double scale = std::min({1.0, max_width / w, max_height / h});
  width = std::max(8, static_cast<int>(w * scale));
  height = std::max(8, static_cast<int>(h * scale));
}

}  // namespace tissueguard::ui
