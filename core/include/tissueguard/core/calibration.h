#pragma once
// Calibration of the meta-policy's thresholds from recorded trials, and the metrics the
// paper reports (confusion table, FPR/FNR, system success, autonomy, KL, ROC AUC).
#include <optional>
#include <string>
#include <vector>

namespace tissueguard {

/// Confusion counts of the meta-policy. Positive = "intervention requested".
/// TP: requested and the policy alone would have failed; FP: requested, would have
/// succeeded; FN: not requested, would have failed; TN: not requested, succeeded.
struct Confusion {
  int tp{0};
  int fp{0};
  int fn{0};
  int tn{0};
  int total() const { return tp + fp + fn + tn; }
};

/// The fractions `tissueguard metrics` prints. A ratio with an empty denominator is NaN.
struct Metrics {
  double accuracy{0};          ///< (TP + TN) / total
  double fpr{0};               ///< FP / (FP + TN)
  double fnr{0};               ///< FN / (FN + TP)
  double system_success{0};    ///< 1 - FN / total: only an unrequested failure fails
  double autonomy{0};          ///< TN / (TN + FP): not-needed trials left autonomous
  double baseline_success{0};  ///< (FP + TN) / total: the policy alone
};

Metrics compute_metrics(const Confusion& c);  // throws EnsembleError on negative counts

/// One calibration trial: the score the meta-policy thresholds (e.g. u_p(1)) and whether
/// the policy alone failed. A request is raised when score > threshold.
struct ScoredTrial {
  double score{0};
  bool failed{false};
};

/// One point of the threshold sweep.
struct SweepPoint {
  double threshold{0};
  Confusion confusion;
  double fpr{0};
  double fnr{0};
  double cost{0};  ///< FN + p_fail_fp * FP
};

/// All distinct cut points of the scores (midpoints, plus one below and one above all).
std::vector<SweepPoint> sweep_thresholds(const std::vector<ScoredTrial>& trials,
                                         double p_fail_fp);

Confusion confusion_at(const std::vector<ScoredTrial>& trials, double threshold);

/// Threshold minimising FN + P(failure|FP) * FP; ties go to the largest threshold
/// (fewest requests). Throws EnsembleError on an empty set.
SweepPoint calibrate_cost(const std::vector<ScoredTrial>& trials, double p_fail_fp);

/// Threshold whose intervention rate (requests / trials) is at most `budget`, with the
/// fewest false negatives among those.
SweepPoint calibrate_budget(const std::vector<ScoredTrial>& trials, double budget);

/// Conformal threshold: with n failure trials, the threshold is below the
/// k-th smallest failure score, k = floor(alpha (n + 1)), so that a new exchangeable
/// failure is missed with probability <= alpha (finite-sample guarantee; see
/// docs/calibration.md). Returns nullopt when n is too small for the requested alpha
/// (k = 0): then no threshold can guarantee it and every trial must be requested.
std::optional<double> conformal_threshold(const std::vector<ScoredTrial>& trials, double alpha);

/// Area under the ROC curve of `score` predicting failure (Mann-Whitney, ties count 1/2).
double roc_auc(const std::vector<ScoredTrial>& trials);

/// A two-sided confidence interval; both bounds NaN where it is undefined.
struct Interval {
  double lo{0};
  double hi{0};
};

/// Wilson score interval of `k` successes in `n` trials at the normal quantile `z`
/// (1.96: 95 %). Unlike the normal approximation it stays inside [0, 1] and is not empty at
/// k = 0 or k = n, the usual case for 20 trials. NaN when n is 0; throws EnsembleError
/// when k is outside [0, n].
Interval wilson_interval(int k, int n, double z = 1.96);

/// The Wilson intervals of the three success rates of Metrics, each of its own trials:
/// system success (total − FN of total), autonomy (TN of TN + FP) and the policy alone
/// (FP + TN of total). Throws EnsembleError on negative counts.
struct MetricIntervals {
  Interval system_success;
  Interval autonomy;
  Interval baseline_success;
};
MetricIntervals metric_intervals(const Confusion& c, double z = 1.96);

/// DeLong's interval of roc_auc at the normal quantile `z` (1.96: 95 %), clipped to
/// [0, 1]: AUC +- z sqrt(var(V10) / m + var(V01) / n), V10 and V01 the per-trial placement
/// values of the m failures and n successes. NaN when either class has fewer than two
/// trials. Asymptotic: with a handful of failures it is wide, which is what it should say.
Interval roc_auc_interval(const std::vector<ScoredTrial>& trials, double z = 1.96);

struct RocPoint {
  double fpr{0};
  double tpr{0};
};
std::vector<RocPoint> roc_curve(const std::vector<ScoredTrial>& trials);

/// Histogram-based KL divergence D(P || Q) of two samples (e.g. successes vs failures):
/// `bins` equal-width bins over the pooled range, each bin count + `smoothing`
/// (Laplace/additive), normalised; natural log. The same code serves raw variances and
/// slopes. Throws EnsembleError on an empty sample or bins < 1.
double kl_divergence(const std::vector<double>& p_sample, const std::vector<double>& q_sample,
                     int bins = 10, double smoothing = 0.5);

/// KL of two histograms given as counts (same length), with additive smoothing.
double kl_divergence_counts(const std::vector<double>& p_counts,
                            const std::vector<double>& q_counts, double smoothing = 0.0);

}  // namespace tissueguard
