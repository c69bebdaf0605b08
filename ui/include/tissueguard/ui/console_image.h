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

}  // namespace tissueguard::ui
