#pragma once
// The project's standard figures, built as Figures (plot.h) from plain data so that the
// console, `tissueguard eval` and `tissueguard calibrate` draw them the same way.
#include <optional>
#include <string>
#include <vector>

#include "tissueguard/render/plot.h"

namespace tissueguard::render {

/// One episode's uncertainty record. Variances are indexed by step t = 0, 1, ...;
/// slopes by t = 1, 2, ... (slope[0] is u(1) = Var(1) - Var(0)).
struct EpisodeSeries {
  std::string title;
  std::vector<double> var_position_mm2, var_rotation_rad;
  std::vector<double> slope_position_mm2, slope_rotation_rad;
  std::optional<double> position_threshold_mm2, rotation_threshold_rad;
  std::vector<int> request_steps, handover_steps;  ///< vertical marks
};

/// Four panels: Var(p), Var(R), u_p(t) with its threshold, u_R(t) with its threshold;
/// request marks in red, hand-over marks in blue on every panel.
Figure episode_figure(const EpisodeSeries& e);

/// FPR and FNR against the threshold (the paper's threshold figure), the chosen threshold
/// as a vertical line.
Figure threshold_sweep_figure(const std::vector<double>& thresholds, const std::vector<double>& fpr,
                              const std::vector<double>& fnr, std::optional<double> chosen,
                              const std::string& quantity_label);

/// Two normalised histograms (successful vs failed trials) on shared bins, with the KL
/// divergence in the title (the paper's variance figure).
Figure distribution_figure(const std::vector<double>& success, const std::vector<double>& failure,
                           double kl_divergence, const std::string& quantity_label,
                           int bins = 20);

struct RocCurve {
  std::string label;
  std::vector<double> fpr, tpr;
};
/// ROC curves with the chance diagonal; the area under each curve goes into its label.
Figure roc_figure(const std::vector<RocCurve>& curves, const std::string& title);

/// Trapezoidal area under a curve given as (fpr, tpr) points, sorted by fpr first.
double area_under_curve(std::vector<double> fpr, std::vector<double> tpr);

}  // namespace tissueguard::render
