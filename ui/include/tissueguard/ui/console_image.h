#pragma once
// The image widget: a rendered RGBA frame turned into terminal cells by libchafa (symbol
// + foreground + background colour per cell). The cells are drawn through ncurses, never as
// chafa's own escape sequences, which would fight ncurses for the screen.
#include <memory>
#include <vector>

#include "tissueguard/render/image.h"

namespace tissueguard::ui {

/// How many colours the terminal has and whether it can show Unicode block symbols.
enum class CellColours { k240, k8, kNone };

struct CellStyle {
  CellColours colours{CellColours::k240};
  bool unicode{true};       ///< false: background-colour cells (spaces) only
  double work_factor{0.4};  ///< chafa's effort, 0..1 (measured: 0.3-0.5 is enough)
  /// Two pixels a cell, converted here rather than by chafa (whose scaling blends
  /// neighbours): an upper half block, foreground the top pixel and background the bottom
  /// one, or without Unicode a space in the colour of the brighter of the two. The console
  /// renders such views at exactly cols x 2 rows pixels, so every pixel shows as it is;
  /// small views read far better this way than as chafa's sub-cell shapes of a larger
  /// picture.
  bool pixel_cells{false};
};

struct Cell {
  char32_t ch{U' '};
  int fg{-1};  ///< palette index (16..255 in 240 mode, 0..7 in 8 mode), -1 default
  int bg{-1};
};

struct CellGrid {
  int cols{0}, rows{0};
  std::vector<Cell> cells;  ///< rows x cols
  const Cell& at(int c, int r) const { return cells[static_cast<std::size_t>(r) * cols + c]; }
};

class ImageToCells {
 public:
  explicit ImageToCells(CellStyle style);
  ~ImageToCells();
  ImageToCells(const ImageToCells&) = delete;
  ImageToCells& operator=(const ImageToCells&) = delete;
  /// Scales `image` to exactly cols x rows cells.
  CellGrid convert(const render::Image& image, int cols, int rows);
  const CellStyle& style() const { return style_; }

 private:
  CellStyle style_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The pixel size to render for a cols x rows cell area (cells are about twice as tall as
/// wide), no larger than max_width x max_height.
void pixels_for_cells(int cols, int rows, int max_width, int max_height, int& width, int& height);

/// Whether a cols x rows view in `style` is drawn two pixels a cell (CellStyle::pixel_cells):
/// views under 6000 cells (an 80x24 terminal's is 40 x 18, a 160x48 one's 80 x 37) and
/// every view without Unicode, where a cell can only be one colour; never without colours
/// (ASCII shapes then).
bool use_pixel_cells(int cols, int rows, const CellStyle& style);

}  // namespace tissueguard::ui
