#include "tissueguard/render/plot.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <iterator>
#include <tuple>

#include "cairo_image.h"
#include "tissueguard/render/png_file.h"

namespace tissueguard::render {

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi) || target < 1) return ticks;
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (double t = first; t <= hi + step * 1e-9; t += step)
    ticks.push_back(std::abs(t) < step * 1e-9 ? 0.0 : t);
  return ticks;
}

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Range {
  double lo{std::numeric_limits<double>::infinity()};
  double hi{-std::numeric_limits<double>::infinity()};
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool valid() const { return lo <= hi; }
};

// Data range of a panel, padded, never empty.
void data_ranges(const Panel& p, double& x0, double& x1, double& y0, double& y1) {
  Range rx, ry;
  for (const auto& s : p.series) {
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      rx.add(s.x[i]);
      ry.add(s.y[i]);
    }
  }
  for (const auto& b : p.bars) {
    for (double e : b.edges) rx.add(e);
    for (double h : b.heights) ry.add(h);
    ry.add(0.0);
  }
  for (const auto& h : p.hlines) ry.add(h.y);
  for (const auto& v : p.vlines) rx.add(v.x);
  if (!rx.valid()) rx = {0, 1};
  if (!ry.valid()) ry = {0, 1};
  if (rx.hi - rx.lo < 1e-12) {
    rx.lo -= 0.5;
    rx.hi += 0.5;
  }
  if (ry.hi - ry.lo < 1e-12) {
    const double d = std::max(1e-6, std::abs(ry.lo) * 0.1);
    ry.lo -= d;
    ry.hi += d;
  }
  const double pad = 0.06 * (ry.hi - ry.lo);
  x0 = rx.lo;
  x1 = rx.hi;
  y0 = ry.lo - pad;
  y1 = ry.hi + pad;
  if (p.x_range) std::tie(x0, x1) = *p.x_range;
  if (p.y_range) std::tie(y0, y1) = *p.y_range;
}

std::string tick_label(double v, double step) {
  char buf[32];
  // The fewest decimals that represent every multiple of the step exactly.
  int decimals = 0;
  while (decimals < 6 && std::abs(step * std::pow(10.0, decimals) -
                                  std::round(step * std::pow(10.0, decimals))) > 1e-6)
    ++decimals;
  if (std::abs(v) >= 1e5 || (std::abs(v) < 1e-4 && v != 0))
    std::snprintf(buf, sizeof buf, "%.2g", v);
  else
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

void set_colour(cairo_t* cr, const Rgb& c, double alpha = 1.0) {
  cairo_set_source_rgba(cr, c.r, c.g, c.b, alpha);
}

void dash(cairo_t* cr, bool on) {
  static const double pattern[] = {6.0, 4.0};
  cairo_set_dash(cr, pattern, on ? 2 : 0, 0);
}

double text_width(cairo_t* cr, const std::string& s) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  return e.x_advance;
}

// `s` at the current font size, or smaller (down to 80 %), or elided in the middle, so that
// it fits in max_w; sets the font size it chose.
std::string fit_text(cairo_t* cr, const std::string& s, double font_px, double max_w) {
  for (double f : {font_px, font_px * 0.9, font_px * 0.8}) {
    cairo_set_font_size(cr, f);
    if (text_width(cr, s) <= max_w) return s;
  }
  // Keep both ends (the beginning says what, the end often which trial); drop whole UTF-8
  // characters from the middle.
  auto is_cont = [](char c) { return (static_cast<unsigned char>(c) & 0xC0) == 0x80; };
  std::size_t cut = s.size() / 2;
  while (cut > 0 && is_cont(s[cut])) --cut;
  std::string head = s.substr(0, cut), tail = s.substr(cut);
  while (!head.empty() || !tail.empty()) {
    const std::string t = head + "\u2026" + tail;
    if (text_width(cr, t) <= max_w) return t;
    if (head.size() >= tail.size()) {
      while (!head.empty() && is_cont(head.back())) head.pop_back();
      if (!head.empty()) head.pop_back();
    } else {
      tail.erase(0, 1);
      while (!tail.empty() && is_cont(tail.front())) tail.erase(0, 1);
    }
  }
  return "\u2026";
}

// Where a legend box of bw x bh goes in the plotting area: the corner that covers the
// fewest drawn data points (lines sampled every few pixels; threshold and event lines
// count too), top right on a tie.
std::pair<double, double> legend_corner(const Panel& p, const PlotArea& a, double bw, double bh) {
  const double pad = 4;
  const std::pair<double, double> corners[] = {{a.x1 - bw - pad, a.y0 + pad},
                                               {a.x0 + pad, a.y0 + pad},
                                               {a.x1 - bw - pad, a.y1 - bh - pad},
                                               {a.x0 + pad, a.y1 - bh - pad}};
  std::vector<std::pair<double, double>> pts;
  auto sample = [&](double xa, double ya, double xb, double yb) {
    const int n = std::max(1, static_cast<int>(std::hypot(xb - xa, yb - ya) / 3.0));
    for (int k = 0; k <= n; ++k) pts.emplace_back(xa + (xb - xa) * k / n, ya + (yb - ya) * k / n);
  };
  for (const auto& s : p.series) {
    bool prev = false;
    double px = 0, py = 0;
    for (std::size_t k = 0; k < s.x.size() && k < s.y.size(); ++k) {
      if (!std::isfinite(s.x[k]) || !std::isfinite(s.y[k])) {
        prev = false;
        continue;
      }
      const double x = a.px(s.x[k]), y = a.py(s.y[k]);
      if (prev)
        sample(px, py, x, y);
      else
        pts.emplace_back(x, y);
      prev = true;
      px = x;
      py = y;
    }
  }
  for (const auto& b : p.bars)
    for (std::size_t k = 0; k + 1 < b.edges.size() && k < b.heights.size(); ++k)
      if (std::isfinite(b.heights[k])) sample(a.px(b.edges[k]), a.py(b.heights[k]), a.px(b.edges[k + 1]), a.py(b.heights[k]));
  for (const auto& h : p.hlines) sample(a.x0, a.py(h.y), a.x1, a.py(h.y));
  for (const auto& v : p.vlines) sample(a.px(v.x), a.y0, a.px(v.x), a.y1);
  std::size_t best = 0, best_count = std::numeric_limits<std::size_t>::max();
  for (std::size_t c = 0; c < std::size(corners); ++c) {
    const auto [bx, by] = corners[c];
    std::size_t count = 0;
    for (const auto& [x, y] : pts)
      if (x >= bx - 2 && x <= bx + bw + 2 && y >= by - 2 && y <= by + bh + 2) ++count;
    if (count < best_count) {
      best_count = count;
      best = c;
    }
  }
  return corners[best];
}

struct Layout {
  double font_px;
  double title_h;
};

Layout base_layout(const Figure& f, int width, int height) {
  Layout l;
  l.font_px = std::clamp(std::min(width, height) / 45.0, 9.0, 18.0);
  l.title_h = f.title.empty() ? 0.0 : l.font_px * 2.0;
  return l;
}

}  // namespace

std::vector<PlotArea> layout_figure(const Figure& f, int width, int height) {
  std::vector<PlotArea> areas;
  const Layout l = base_layout(f, width, height);
  const int n = static_cast<int>(f.panels.size());
  if (n == 0) return areas;
  const int cols = std::max(1, std::min(f.columns, n));
  const int rows = (n + cols - 1) / cols;
  const double cell_w = static_cast<double>(width) / cols;
  const double cell_h = (height - l.title_h) / rows;
  for (int i = 0; i < n; ++i) {
    const Panel& p = f.panels[i];
    const int r = i / cols, c = i % cols;
    PlotArea a;
    const double left = l.font_px * (p.y_label.empty() ? 4.5 : 6.8);
    const double right = l.font_px * 1.0;
    const double top = l.font_px * (p.title.empty() ? 0.8 : 2.0);
    const double bottom = l.font_px * (p.x_label.empty() ? 2.0 : 3.4);
    a.x0 = c * cell_w + left;
    a.x1 = (c + 1) * cell_w - right;
    a.y0 = l.title_h + r * cell_h + top;
    a.y1 = l.title_h + (r + 1) * cell_h - bottom;
    if (a.x1 < a.x0 + 10) a.x1 = a.x0 + 10;
    if (a.y1 < a.y0 + 10) a.y1 = a.y0 + 10;
    data_ranges(p, a.data_x0, a.data_x1, a.data_y0, a.data_y1);
    areas.push_back(a);
  }
  return areas;
}

Image draw_figure(const Figure& f, int width, int height) {
  if (width < 16 || height < 16 || width > 16384 || height > 16384)
    throw std::invalid_argument("draw_figure: bad size " + std::to_string(width) + "x" +
                                std::to_string(height));
  Image white(width, height, Rgba{255, 255, 255, 255});
  cairo_surface_t* surface = detail::surface_from_image(white);
  cairo_t* cr = cairo_create(surface);
  const Layout l = base_layout(f, width, height);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);

  if (!f.title.empty()) {
    const std::string title = fit_text(cr, f.title, l.font_px * 1.2, width - l.font_px * 1.0);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_move_to(cr, (width - text_width(cr, title)) / 2, l.title_h * 0.7);
    cairo_show_text(cr, title.c_str());
  }

  const std::vector<PlotArea> areas = layout_figure(f, width, height);
  for (std::size_t i = 0; i < areas.size(); ++i) {
    const Panel& p = f.panels[i];
    const PlotArea& a = areas[i];
    cairo_set_font_size(cr, l.font_px);
    cairo_set_line_width(cr, 1.0);
    dash(cr, false);

    // Grid and tick labels.
    const auto xt = nice_ticks(a.data_x0, a.data_x1, std::max(2, static_cast<int>((a.x1 - a.x0) / (l.font_px * 6))));
    const auto yt = nice_ticks(a.data_y0, a.data_y1, std::max(2, static_cast<int>((a.y1 - a.y0) / (l.font_px * 3))));
    const double xstep = xt.size() > 1 ? xt[1] - xt[0] : 1.0;
    const double ystep = yt.size() > 1 ? yt[1] - yt[0] : 1.0;
    for (double t : xt) {
      const double x = std::round(a.px(t)) + 0.5;
      if (p.grid) {
        cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
        cairo_move_to(cr, x, a.y0);
        cairo_line_to(cr, x, a.y1);
        cairo_stroke(cr);
      }
      cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
      const std::string s = tick_label(t, xstep);
      cairo_move_to(cr, x - text_width(cr, s) / 2, a.y1 + l.font_px * 1.3);
      cairo_show_text(cr, s.c_str());
    }
    double ytick_w = 0;
    for (double t : yt) {
      const double y = std::round(a.py(t)) + 0.5;
      if (p.grid) {
        cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
        cairo_move_to(cr, a.x0, y);
        cairo_line_to(cr, a.x1, y);
        cairo_stroke(cr);
      }
      cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
      const std::string s = tick_label(t, ystep);
      ytick_w = std::max(ytick_w, text_width(cr, s));
      cairo_move_to(cr, a.x0 - text_width(cr, s) - l.font_px * 0.4, y + l.font_px * 0.35);
      cairo_show_text(cr, s.c_str());
    }

    cairo_save(cr);
    cairo_rectangle(cr, a.x0, a.y0, a.x1 - a.x0, a.y1 - a.y0);
    cairo_clip(cr);

    for (const auto& b : p.bars) {
      for (std::size_t k = 0; k + 1 < b.edges.size() && k < b.heights.size(); ++k) {
        if (!std::isfinite(b.heights[k])) continue;
        const double xa = a.px(b.edges[k]), xb = a.px(b.edges[k + 1]);
        const double ya = a.py(b.heights[k]), yb = a.py(std::max(a.data_y0, 0.0));
        set_colour(cr, b.colour, b.alpha);
        cairo_rectangle(cr, xa, std::min(ya, yb), xb - xa, std::abs(yb - ya));
        cairo_fill_preserve(cr);
        set_colour(cr, b.colour, std::min(1.0, b.alpha + 0.35));
        cairo_stroke(cr);
      }
    }
    for (const auto& v : p.vlines) {
      set_colour(cr, v.colour);
      cairo_set_line_width(cr, 1.5);
      dash(cr, v.dashed);
      const double x = std::round(a.px(v.x)) + 0.5;
      cairo_move_to(cr, x, a.y0);
      cairo_line_to(cr, x, a.y1);
      cairo_stroke(cr);
    }
    for (const auto& h : p.hlines) {
      set_colour(cr, h.colour);
      cairo_set_line_width(cr, 1.5);
      dash(cr, h.dashed);
      const double y = std::round(a.py(h.y)) + 0.5;
      cairo_move_to(cr, a.x0, y);
      cairo_line_to(cr, a.x1, y);
      cairo_stroke(cr);
    }
    for (const auto& s : p.series) {
      set_colour(cr, s.colour);
      cairo_set_line_width(cr, s.width_px);
      dash(cr, s.dashed);
      bool pen = false;
      for (std::size_t k = 0; k < s.x.size() && k < s.y.size(); ++k) {
        if (!std::isfinite(s.x[k]) || !std::isfinite(s.y[k])) {
          pen = false;
          continue;
        }
        if (pen)
          cairo_line_to(cr, a.px(s.x[k]), a.py(s.y[k]));
        else
          cairo_move_to(cr, a.px(s.x[k]), a.py(s.y[k]));
        pen = true;
      }
      cairo_stroke(cr);
      if (s.markers) {
        dash(cr, false);
        for (std::size_t k = 0; k < s.x.size() && k < s.y.size(); ++k) {
          if (!std::isfinite(s.x[k]) || !std::isfinite(s.y[k])) continue;
          cairo_arc(cr, a.px(s.x[k]), a.py(s.y[k]), s.width_px + 1.5, 0, 2 * kPi);
          cairo_fill(cr);
        }
      }
    }
    dash(cr, false);
    cairo_restore(cr);

    // Frame, labels, title.
    cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
    cairo_set_line_width(cr, 1.0);
    cairo_rectangle(cr, std::round(a.x0) + 0.5, std::round(a.y0) + 0.5, std::round(a.x1 - a.x0),
                    std::round(a.y1 - a.y0));
    cairo_stroke(cr);
    if (!p.title.empty()) {
      const std::string title = fit_text(cr, p.title, l.font_px * 1.05, a.x1 - a.x0);
      cairo_move_to(cr, (a.x0 + a.x1 - text_width(cr, title)) / 2, a.y0 - l.font_px * 0.6);
      cairo_show_text(cr, title.c_str());
      cairo_set_font_size(cr, l.font_px);
    }
    if (!p.x_label.empty()) {
      cairo_move_to(cr, (a.x0 + a.x1 - text_width(cr, p.x_label)) / 2, a.y1 + l.font_px * 2.8);
      cairo_show_text(cr, p.x_label.c_str());
    }
    if (!p.y_label.empty()) {
      cairo_save(cr);
      // Left of the widest tick label (the rotated text's glyphs lie left of this line),
      // never out of the panel's cell.
      const double cell_left = a.x0 - l.font_px * 6.8;
      const double x = std::max(cell_left + l.font_px * 1.0, a.x0 - ytick_w - l.font_px * 0.9);
      cairo_move_to(cr, x, (a.y0 + a.y1 + text_width(cr, p.y_label)) / 2);
      cairo_rotate(cr, -kPi / 2);
      cairo_show_text(cr, p.y_label.c_str());
      cairo_restore(cr);
    }

    // Legend: every labelled element, inside the plot in the corner that hides least.
    if (p.legend) {
      struct Entry {
        std::string label;
        Rgb colour;
        bool dashed;
        bool box;
      };
      std::vector<Entry> entries;
      for (const auto& s : p.series)
        if (!s.label.empty()) entries.push_back({s.label, s.colour, s.dashed, false});
      for (const auto& b : p.bars)
        if (!b.label.empty()) entries.push_back({b.label, b.colour, false, true});
      for (const auto& h : p.hlines)
        if (!h.label.empty()) entries.push_back({h.label, h.colour, h.dashed, false});
      for (const auto& v : p.vlines)
        if (!v.label.empty()) entries.push_back({v.label, v.colour, v.dashed, false});
      if (!entries.empty()) {
        double wmax = 0;
        for (const auto& e : entries) wmax = std::max(wmax, text_width(cr, e.label));
        const double lh = l.font_px * 1.3, sw = l.font_px * 2.0;
        const double bw = wmax + sw + l.font_px * 1.2, bh = lh * entries.size() + l.font_px * 0.4;
        const auto [bx, by] = legend_corner(p, a, bw, bh);
        cairo_set_source_rgba(cr, 1, 1, 1, 0.85);
        cairo_rectangle(cr, bx, by, bw, bh);
        cairo_fill_preserve(cr);
        cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
        cairo_stroke(cr);
        for (std::size_t k = 0; k < entries.size(); ++k) {
          const double cy = by + l.font_px * 0.2 + lh * (k + 0.5);
          const auto& e = entries[k];
          if (e.box) {
            set_colour(cr, e.colour, 0.6);
            cairo_rectangle(cr, bx + 4, cy - l.font_px * 0.35, sw - 4, l.font_px * 0.7);
            cairo_fill(cr);
          } else {
            set_colour(cr, e.colour);
            cairo_set_line_width(cr, 2.0);
            dash(cr, e.dashed);
            cairo_move_to(cr, bx + 4, cy);
            cairo_line_to(cr, bx + sw, cy);
            cairo_stroke(cr);
            dash(cr, false);
          }
          cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
          cairo_move_to(cr, bx + sw + l.font_px * 0.5, cy + l.font_px * 0.35);
          cairo_show_text(cr, e.label.c_str());
        }
      }
    }
  }
  cairo_destroy(cr);
  Image out = detail::image_from_surface(surface);
  cairo_surface_destroy(surface);
  return out;
}

void write_figure_png(const Figure& figure, int width, int height, const std::string& path) {
  write_png(path, draw_figure(figure, width, height));
}

}  // namespace tissueguard::render
