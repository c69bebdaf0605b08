#pragma once
// Does the ensemble's spread rank its own error? Per sample of a test set: the members'
// predictions, the error of their mean against the label and their spread (Var_p, the
// meta-policy's own aggregate()), and a summary of how well the spread orders the error,
// beside the trivial score |p-hat| (long predicted moves have long errors) and the oracle
// (the error itself). Torch-free: the predictions come from validate_ensemble.
#include <cstdint>
#include <string>
#include <vector>

#include "tissueguard/core/uncertainty.h"
#include "tissueguard/train/trainer.h"

namespace tissueguard::train {

/// One sample, aggregated as the loop aggregates (tissueguard::aggregate).
struct SpreadRow {
  SamplePredictions sample;
  EnsembleEstimate estimate;     ///< p-hat, R-hat, Var_p [mm^2], Var_R [rad]
  double error_mm{0};            ///< |p-hat - p|
  double rotation_error_deg{0};  ///< geodesic angle(R-hat, R)
  double predicted_norm_mm{0};   ///< |p-hat|, the trivial score
};

/// Throws EnsembleError (fewer than 2 members, a non-finite prediction, a non-rotation).
std::vector<SpreadRow> spread_rows(const std::vector<SamplePredictions>& samples);

/// The per-sample CSV (the only writer of this schema; header in spread.cpp): the sample's
/// index, the label, per member its translation [mm] and rotation vector [rad], the
/// ensemble's error and spread. Throws io::OutputError naming the file when it cannot be
/// written, ModelError when the rows disagree on the member count.
void write_spread_csv(const std::string& path, const std::vector<SpreadRow>& rows);

/// Spearman's rank correlation (Pearson on average ranks, so ties count half). NaN when
/// either list is constant; throws std::invalid_argument on lists of different length or
/// shorter than 2.
double spearman(const std::vector<double>& x, const std::vector<double>& y);

/// Area under the ROC curve of `score` for `positive` (the Mann-Whitney probability that a
/// positive scores above a negative, ties half). NaN when either class is empty; throws
/// std::invalid_argument on lists of different length.
double auroc(const std::vector<double>& score, const std::vector<bool>& positive);

/// A figure with its bootstrap percentile interval (95 %).
struct Interval {
  double value{0}, lo{0}, hi{0};
};

/// The samples ordered by a score and cut into five equal groups (the last takes the
/// remainder): the score's range and the error in each.
struct QuintileRow {
  double score_lo{0}, score_hi{0};
  long samples{0};
  double mean_error_mm{0}, median_error_mm{0};
  double above_fraction{0};  ///< of samples with error above the threshold
  /// Spearman of Var_p with the error inside the group: in the groups of |p-hat|, what the
  /// spread tells about the error beyond the move's length (NaN for a constant group).
  double spread_spearman{0};
};

struct ScoreSummary {
  Interval spearman;  ///< score against error
  Interval auroc;     ///< score for "error above the threshold"
  std::vector<QuintileRow> quintiles;
};

struct SpreadSummary {
  long samples{0};
  double threshold_mm{0};
  long above{0};  ///< samples with error above threshold_mm
  int resamples{0};
  ScoreSummary spread;     ///< Var_p
  ScoreSummary predicted;  ///< |p-hat|, the trivial baseline
  ScoreSummary oracle;     ///< the error itself: the ceiling (Spearman 1, AUROC 1)
  /// Var_p's figure minus |p-hat|'s, on the same resamples (paired): above zero with its
  /// interval, the spread ranks the error better than the trivial score.
  Interval spearman_gain, auroc_gain;
};

/// Bootstrap over samples (`resamples` draws with replacement, seeded). Throws
/// std::invalid_argument on fewer than 5 rows or a threshold that is not positive.
SpreadSummary summarise_spread(const std::vector<SpreadRow>& rows, double threshold_mm,
                               int resamples = 1000, std::uint64_t seed = 1);

/// The summary as Markdown tables (what `validate --spread` prints).
std::string format_spread_summary(const SpreadSummary& s);

}  // namespace tissueguard::train
