#include "tissueguard/ui/console_plot.h"

#include <algorithm>
#include <cmath>

namespace tissueguard::ui {

namespace {

// Braille dot bits by (column, row) inside a cell: U+2800 + bits.
constexpr unsigned kDot[2][4] = {{0x01, 0x02, 0x04, 0x40}, {0x08, 0x10, 0x20, 0x80}};

struct DotGrid {
  int w, h;  // in dots
  std::vector<unsigned char> kind;  // 0 none, else CellInk value
  DotGrid(int ww, int hh) : w(ww), h(hh), kind(static_cast<std::size_t>(ww) * hh, 0) {}
  void set(int x, int y, CellInk k) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    unsigned char& c = kind[static_cast<std::size_t>(y) * w + x];
    // The series wins over the threshold line, which wins over marks.
    if (c == 0 || static_cast<int>(k) < c) c = static_cast<unsigned char>(k);
  }
  void line(int x0, int y0, int x1, int y1, CellInk k) {
    const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
    const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
    int err = dx + dy;
    for (;;) {
      set(x0, y0, k);
      if (x0 == x1 && y0 == y1) break;
      const int e2 = 2 * err;
      if (e2 >= dy) {
        err += dy;
        x0 += sx;
      }
      if (e2 <= dx) {
        err += dx;
        y0 += sy;
      }
    }
  }
};

}  // namespace

TextPlot draw_text_plot(const TextPlotInput& in, int cols, int rows, bool braille) {
  TextPlot p;
  p.cols = std::max(1, cols);
  p.rows = std::max(1, rows);
  const int sub_x = braille ? 2 : 1, sub_y = braille ? 4 : 1;
  const int dots_w = p.cols * sub_x, dots_h = p.rows * sub_y;

  // x: the most recent steps that fit at one dot column per step, at least min_steps.
  const int n = static_cast<int>(in.values.size());
  const int span = std::max({in.min_steps, 2, std::min(n, dots_w)});
  p.last_step = in.first_step + std::max(n, span) - 1;
  p.first_step = p.last_step - span + 1;
  auto x_of = [&](int step) {
    return static_cast<int>(std::lround(static_cast<double>(step - p.first_step) / (span - 1) * (dots_w - 1)));
  };

  // y: the visible values and the threshold, padded.
  double lo = 1e300, hi = -1e300;
  for (int i = 0; i < n; ++i) {
    const int step = in.first_step + i;
    if (step < p.first_step || !std::isfinite(in.values[i])) continue;
    lo = std::min(lo, in.values[i]);
    hi = std::max(hi, in.values[i]);
  }
  if (in.threshold && std::isfinite(*in.threshold)) {
    lo = std::min(lo, *in.threshold);
    hi = std::max(hi, *in.threshold);
  }
  if (!(hi >= lo)) {
    lo = -1;
    hi = 1;
  }
  if (hi - lo < 1e-9) {
    lo -= 0.5;
    hi += 0.5;
  }
  const double pad = 0.08 * (hi - lo);
  p.y_lo = lo - pad;
  p.y_hi = hi + pad;
  auto y_of = [&](double v) {
    const double f = (v - p.y_lo) / (p.y_hi - p.y_lo);
    return std::clamp(static_cast<int>(std::lround((1.0 - f) * (dots_h - 1))), 0, dots_h - 1);
  };

  DotGrid g(dots_w, dots_h);
  for (int s : in.marks) {
    if (s < p.first_step || s > p.last_step) continue;
    const int x = x_of(s);
    for (int y = 0; y < dots_h; y += braille ? 2 : 1) g.set(x, y, CellInk::kMark);
  }
  if (in.threshold && std::isfinite(*in.threshold)) {
    const int y = y_of(*in.threshold);
    for (int x = 0; x < dots_w; ++x)
      if (!braille || (x % 4) < 3) g.set(x, y, CellInk::kThreshold);  // dashed in braille
  }
  bool have_prev = false;
  int px = 0, py = 0;
  for (int i = 0; i < n; ++i) {
    const int step = in.first_step + i;
    if (step < p.first_step || !std::isfinite(in.values[i])) {
      have_prev = false;
      continue;
    }
    const int x = x_of(step), y = y_of(in.values[i]);
    if (have_prev && braille)
      g.line(px, py, x, y, CellInk::kSeries);
    else
      g.set(x, y, CellInk::kSeries);
    px = x;
    py = y;
    have_prev = true;
  }

  p.text.assign(p.rows, std::u32string(p.cols, U' '));
  p.ink.assign(p.rows, std::vector<CellInk>(p.cols, CellInk::kEmpty));
  for (int r = 0; r < p.rows; ++r)
    for (int c = 0; c < p.cols; ++c) {
      unsigned bits = 0;
      int best = 0;
      for (int dy = 0; dy < sub_y; ++dy)
        for (int dx = 0; dx < sub_x; ++dx) {
          const int k = g.kind[static_cast<std::size_t>(r * sub_y + dy) * dots_w + c * sub_x + dx];
          if (k == 0) continue;
          if (braille) bits |= kDot[dx][dy];
          if (best == 0 || k < best) best = k;
        }
      if (best == 0) continue;
      const auto ink = static_cast<CellInk>(best);
      p.ink[r][c] = ink;
      if (braille)
        p.text[r][c] = static_cast<char32_t>(0x2800 + bits);
      else
        p.text[r][c] = ink == CellInk::kSeries ? U'*' : ink == CellInk::kThreshold ? U'-' : U'|';
    }
  return p;
}

}  // namespace tissueguard::ui
