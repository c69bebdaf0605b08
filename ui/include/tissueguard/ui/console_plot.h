#pragma once
// A time series against a threshold, drawn in terminal cells: Unicode braille (2 x 4 dots a
// cell) where the locale allows, otherwise one ASCII character a cell. Pure function, so
// the plot can be checked without a terminal.
#include <optional>
#include <string>
#include <vector>

namespace tissueguard::ui {

enum class CellInk { kEmpty, kSeries, kThreshold, kMark, kAxis };

struct TextPlot {
  int cols{0}, rows{0};
  std::vector<std::u32string> text;     ///< rows x cols characters
  std::vector<std::vector<CellInk>> ink;  ///< what each cell shows (the colour to use)
  double y_lo{0}, y_hi{1};              ///< the value range shown
  int first_step{1}, last_step{1};      ///< the steps shown, left to right
};

struct TextPlotInput {
  std::vector<double> values;     ///< one per step, first at step `first_step`
  int first_step{1};
  std::optional<double> threshold;
  std::vector<int> marks;         ///< steps drawn as vertical marks (requests)
  int min_steps{10};              ///< the x axis spans at least this many steps
};

/// `braille` false: ASCII ('*' series, '-' threshold, '|' marks).
TextPlot draw_text_plot(const TextPlotInput& in, int cols, int rows, bool braille);

}  // namespace tissueguard::ui
