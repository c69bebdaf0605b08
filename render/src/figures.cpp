#include "tissueguard/render/figures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

namespace tissueguard::render {

namespace {

const Rgb kBlue{0.12, 0.35, 0.75};
const Rgb kOrange{0.9, 0.45, 0.1};
const Rgb kRed{0.85, 0.1, 0.1};
const Rgb kHandover{0.1, 0.55, 0.85};
const Rgb kGreen{0.15, 0.6, 0.25};

std::vector<double> steps_from(std::size_t n, int first) {
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) x[i] = static_cast<double>(first + static_cast<int>(i));
  return x;
}

void add_marks(Panel& p, const EpisodeSeries& e) {
  bool first = true;
  for (int s : e.request_steps) {
    p.vlines.push_back({static_cast<double>(s), first ? "request" : "", kRed, false});
    first = false;
  }
  first = true;
  for (int s : e.handover_steps) {
    p.vlines.push_back({static_cast<double>(s), first ? "hand-over" : "", kHandover, false});
    first = false;
  }
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

Figure episode_figure(const EpisodeSeries& e) {
  Figure f;
  f.title = e.title;
  f.columns = 2;
  Panel vp;
  vp.title = "positional variance Var(p)";
  vp.x_label = "step t";
  vp.y_label = "mm^2";
  vp.series.push_back({"Var(p)", steps_from(e.var_position_mm2.size(), 0), e.var_position_mm2, kBlue, 1.8, false, true});
  Panel vr;
  vr.title = "rotational variance Var(R)";
  vr.x_label = "step t";
  vr.y_label = "rad";
  vr.series.push_back({"Var(R)", steps_from(e.var_rotation_rad.size(), 0), e.var_rotation_rad, kOrange, 1.8, false, true});
  Panel up;
  up.title = "positional slope u_p(t)";
  up.x_label = "step t";
  up.y_label = "mm^2 / step";
  up.series.push_back({"u_p", steps_from(e.slope_position_mm2.size(), 1), e.slope_position_mm2, kBlue, 1.8, false, true});
  if (e.position_threshold_mm2)
    up.hlines.push_back({*e.position_threshold_mm2, "threshold " + fmt("%.4g", *e.position_threshold_mm2), kRed, true});
  Panel ur;
  ur.title = "rotational slope u_R(t)";
  ur.x_label = "step t";
  ur.y_label = "rad / step";
  ur.series.push_back({"u_R", steps_from(e.slope_rotation_rad.size(), 1), e.slope_rotation_rad, kOrange, 1.8, false, true});
  if (e.rotation_threshold_rad)
    ur.hlines.push_back({*e.rotation_threshold_rad, "threshold " + fmt("%.4g", *e.rotation_threshold_rad), kRed, true});
  // One shared step axis so the marks line up across panels.
  const std::size_t n = std::max({e.var_position_mm2.size(), e.var_rotation_rad.size(),
                                  e.slope_position_mm2.size() + 1, e.slope_rotation_rad.size() + 1,
                                  std::size_t{2}});
  double xmax = static_cast<double>(n - 1);
  for (int s : e.request_steps) xmax = std::max(xmax, static_cast<double>(s));
  for (int s : e.handover_steps) xmax = std::max(xmax, static_cast<double>(s));
  for (Panel* p : {&vp, &vr, &up, &ur}) {
    add_marks(*p, e);
    // Half a step of margin so that a mark on the last step is not hidden by the frame.
    p->x_range = std::make_pair(-0.25, std::max(1.0, xmax) + 0.5);
  }
  f.panels = {vp, vr, up, ur};
  return f;
}

Figure threshold_sweep_figure(const std::vector<double>& thresholds, const std::vector<double>& fpr,
                              const std::vector<double>& fnr, std::optional<double> chosen,
                              const std::string& quantity_label) {
  Figure f;
  f.title = "error rates against the threshold on " + quantity_label;
  Panel p;
  p.x_label = "threshold on " + quantity_label;
  p.y_label = "rate";
  p.series.push_back({"false positive rate", thresholds, fpr, kBlue, 2.0, false, false});
  p.series.push_back({"false negative rate", thresholds, fnr, kOrange, 2.0, false, false});
  if (chosen) p.vlines.push_back({*chosen, "chosen " + fmt("%.3f", *chosen), kRed, true});
  p.y_range = std::make_pair(-0.02, 1.02);
  f.panels.push_back(p);
  return f;
}

Figure distribution_figure(const std::vector<double>& success, const std::vector<double>& failure,
                           double kl_divergence, const std::string& quantity_label, int bins) {
  bins = std::max(1, bins);
  double lo = 1e300, hi = -1e300;
  for (const auto* v : {&success, &failure})
    for (double x : *v)
      if (std::isfinite(x)) {
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
  if (!(hi >= lo)) {
    lo = 0;
    hi = 1;
  }
  if (hi - lo < 1e-12) {
    lo -= 0.5;
    hi += 0.5;
  }
  std::vector<double> edges(bins + 1);
  for (int i = 0; i <= bins; ++i) edges[i] = lo + (hi - lo) * i / bins;
  auto density = [&](const std::vector<double>& v) {
    std::vector<double> h(bins, 0.0);
    std::size_t n = 0;
    for (double x : v) {
      if (!std::isfinite(x)) continue;
      int k = static_cast<int>((x - lo) / (hi - lo) * bins);
      h[std::clamp(k, 0, bins - 1)] += 1.0;
      ++n;
    }
    const double w = (hi - lo) / bins;
    if (n > 0)
      for (double& c : h) c /= static_cast<double>(n) * w;  // a density: integrates to 1
    return h;
  };
  Figure f;
  f.title = quantity_label + ": successful vs failed trials (KL = " + fmt("%.3f", kl_divergence) + ")";
  Panel p;
  p.x_label = quantity_label;
  p.y_label = "density";
  p.bars.push_back({"success (n=" + std::to_string(success.size()) + ")", edges, density(success), kGreen, 0.45});
  p.bars.push_back({"failure (n=" + std::to_string(failure.size()) + ")", edges, density(failure), kRed, 0.45});
  f.panels.push_back(p);
  return f;
}

double area_under_curve(std::vector<double> fpr, std::vector<double> tpr) {
  const std::size_t n = std::min(fpr.size(), tpr.size());
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return fpr[a] < fpr[b] || (fpr[a] == fpr[b] && tpr[a] < tpr[b]);
  });
  double area = 0;
  for (std::size_t k = 1; k < n; ++k) {
    const std::size_t i = order[k - 1], j = order[k];
    area += (fpr[j] - fpr[i]) * (tpr[j] + tpr[i]) / 2.0;
  }
  return area;
}

Figure roc_figure(const std::vector<RocCurve>& curves, const std::string& title) {
  static const Rgb palette[] = {{0.12, 0.35, 0.75}, {0.9, 0.45, 0.1}, {0.15, 0.6, 0.25},
                                {0.6, 0.2, 0.7}, {0.85, 0.1, 0.1}};
  Figure f;
  f.title = title;
  Panel p;
  p.x_label = "false positive rate";
  p.y_label = "true positive rate";
  p.x_range = std::make_pair(0.0, 1.0);
  p.y_range = std::make_pair(0.0, 1.0);
  p.series.push_back({"chance", {0.0, 1.0}, {0.0, 1.0}, {0.6, 0.6, 0.6}, 1.0, true, false});
  for (std::size_t i = 0; i < curves.size(); ++i) {
    const auto& c = curves[i];
    // Draw in fpr order so the polyline does not fold back on itself.
    std::vector<std::size_t> order(std::min(c.fpr.size(), c.tpr.size()));
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return c.fpr[a] < c.fpr[b] || (c.fpr[a] == c.fpr[b] && c.tpr[a] < c.tpr[b]);
    });
    Series s;
    for (std::size_t k : order) {
      s.x.push_back(c.fpr[k]);
      s.y.push_back(c.tpr[k]);
    }
    s.label = c.label + " (AUC " + fmt("%.3f", area_under_curve(c.fpr, c.tpr)) + ")";
    s.colour = palette[i % 5];
    s.width_px = 2.0;
    p.series.push_back(s);
  }
  f.panels.push_back(p);
  return f;
}

}  // namespace tissueguard::render
