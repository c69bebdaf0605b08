#pragma once
// 2D figures drawn with cairo: panels of line series, histogram bars, horizontal threshold
// lines and vertical event marks, with axes, ticks, labels and a legend. The console's
// snapshot plots and the evaluation's figures (threshold sweeps, distributions, ROC) are
// all Figures.
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "tissueguard/render/colour.h"
#include "tissueguard/render/image.h"

namespace tissueguard::render {

struct Series {
  std::string label;
  std::vector<double> x, y;  ///< same length; non-finite points break the line
  Rgb colour{0.1, 0.3, 0.8};
  double width_px{1.8};
  bool dashed{false};
  bool markers{false};
};

/// A histogram: bin edges (n + 1) and heights (n).
struct Bars {
  std::string label;
  std::vector<double> edges, heights;
  Rgb colour{0.2, 0.5, 0.9};
  double alpha{0.45};
};

struct HLine {
  double y{0};
  std::string label;
  Rgb colour{0.85, 0.1, 0.1};
  bool dashed{true};
};

struct VLine {
  double x{0};
  std::string label;
  Rgb colour{0.5, 0.5, 0.5};
  bool dashed{false};
};

struct Panel {
  std::string title, x_label, y_label;
  std::vector<Series> series;
  std::vector<Bars> bars;
  std::vector<HLine> hlines;
  std::vector<VLine> vlines;
  std::optional<std::pair<double, double>> x_range, y_range;  ///< default: fit the data
  bool legend{true};
  bool grid{true};
};

struct Figure {
  std::string title;
  int columns{1};  ///< panels fill rows of this many, left to right
  std::vector<Panel> panels;
};

/// Pixel rectangle of a panel's plotting area (inside the axes).
struct PlotArea {
  double x0{0}, y0{0}, x1{0}, y1{0};  ///< [px], y0 top
  double data_x0{0}, data_x1{1}, data_y0{0}, data_y1{1};  ///< the data range shown
  double px(double x) const { return x0 + (x - data_x0) / (data_x1 - data_x0) * (x1 - x0); }
  double py(double y) const { return y1 - (y - data_y0) / (data_y1 - data_y0) * (y1 - y0); }
};

/// Draws the figure on a white background at width x height [px].
Image draw_figure(const Figure& figure, int width, int height);
/// The plotting areas draw_figure uses, one per panel, in panel order.
std::vector<PlotArea> layout_figure(const Figure& figure, int width, int height);
/// draw_figure + write_png.
void write_figure_png(const Figure& figure, int width, int height, const std::string& path);

/// Round tick positions covering [lo, hi] (about `target` of them).
std::vector<double> nice_ticks(double lo, double hi, int target = 6);

}  // namespace tissueguard::render
