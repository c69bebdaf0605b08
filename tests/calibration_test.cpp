#include <doctest/doctest.h>

#include <cmath>

#include "tissueguard/core/calibration.h"
#include "tissueguard/core/error.h"

using namespace tissueguard;

TEST_CASE("the paper's positional counts give its reported metrics") {
  // Table I, positional, chicken + bovine: TP 10+9, FN 1+1, FP 3+1, TN 6+9.
  auto m = compute_metrics({19, 4, 2, 15});
  CHECK(m.accuracy == doctest::Approx(0.85));
  CHECK(m.fpr == doctest::Approx(0.2105).epsilon(1e-3));
  CHECK(m.fnr == doctest::Approx(0.0952).epsilon(1e-3));
  CHECK(m.system_success == doctest::Approx(0.95));
  CHECK(m.autonomy == doctest::Approx(0.7895).epsilon(1e-3));
  CHECK(m.baseline_success == doctest::Approx(0.475));
}

TEST_CASE("an empty denominator gives NaN rather than a made-up rate") {
  auto m = compute_metrics({0, 0, 0, 5});
  CHECK(std::isnan(m.fnr));
  CHECK(m.fpr == doctest::Approx(0.0));
  CHECK_THROWS_AS(compute_metrics({-1, 0, 0, 0}), EnsembleError);
}

namespace {
// Successes score -1, -0.8, -0.6; failures score -0.2, 0.0, 0.3. Any threshold in
// (-0.6, -0.2) separates them perfectly: the cost-optimal cut is the midpoint -0.4.
std::vector<ScoredTrial> separable() {
  return {{-1.0, false}, {-0.8, false}, {-0.6, false}, {-0.2, true}, {0.0, true}, {0.3, true}};
}
}  // namespace

TEST_CASE("cost calibration finds the separating threshold of a separable set") {
  auto best = calibrate_cost(separable(), 0.5);
  CHECK(best.threshold == doctest::Approx(-0.4));
  CHECK(best.confusion.fn == 0);
  CHECK(best.confusion.fp == 0);
  CHECK(best.cost == doctest::Approx(0.0));
}

TEST_CASE("a costly false negative pushes the threshold down, a free one up") {
  // One failure (-0.7) hides among the successes. With P(fail|FP) = 0.1 catching it
  // (threshold below -0.7: 1 FP at -0.6, cost 0.1) beats missing it (cost 1).
  auto t = separable();
  t.push_back({-0.7, true});
  auto low = calibrate_cost(t, 0.1);
  CHECK(low.confusion.fn == 0);
  CHECK(low.confusion.fp == 1);
  CHECK(low.threshold == doctest::Approx(-0.75));
  // With P = 1 the FP costs as much as the FN: ties go to the larger threshold.
  auto high = calibrate_cost(t, 1.0);
  CHECK(high.confusion.fn == 1);
  CHECK(high.confusion.fp == 0);
}

TEST_CASE("the sweep covers request-all and request-none and its rates are monotone") {
  auto pts = sweep_thresholds(separable(), 0.5);
  REQUIRE(pts.size() == 7);  // 6 distinct scores: 5 midpoints + 2 ends
  CHECK(pts.front().fpr == doctest::Approx(1.0));
  CHECK(pts.back().fnr == doctest::Approx(1.0));
  for (std::size_t i = 1; i < pts.size(); ++i) {
    CHECK(pts[i].fpr <= pts[i - 1].fpr);
    CHECK(pts[i].fnr >= pts[i - 1].fnr);
  }
}

TEST_CASE("budget calibration keeps the intervention rate within the budget") {
  auto b = calibrate_budget(separable(), 0.34);  // at most 2 of 6 requests
  CHECK(b.confusion.tp + b.confusion.fp <= 2);
  CHECK(b.confusion.fn == 1);
}

TEST_CASE("the conformal threshold sits below the k-th smallest failure score") {
  // 9 failures with scores 1..9; alpha = 0.2: k = floor(0.2 * 10) = 2, so the threshold is
  // just below 2: only the failure scoring 1 is missed, 1/9 <= 0.2.
  std::vector<ScoredTrial> t;
  for (int i = 1; i <= 9; ++i) t.push_back({static_cast<double>(i), true});
  t.push_back({-5.0, false});
  auto th = conformal_threshold(t, 0.2);
  REQUIRE(th.has_value());
  CHECK(*th < 2.0);
  CHECK(*th > 1.999999);
  CHECK(confusion_at(t, *th).fn == 1);
  // alpha = 0.05 with 9 failures: k = floor(0.5) = 0, no threshold can guarantee it.
  CHECK_FALSE(conformal_threshold(t, 0.05).has_value());
}

TEST_CASE("AUROC is 1 for a separable set, 0.5 for identical scores") {
  CHECK(roc_auc(separable()) == doctest::Approx(1.0));
  std::vector<ScoredTrial> same{{0, true}, {0, false}, {0, true}, {0, false}};
  CHECK(roc_auc(same) == doctest::Approx(0.5));
  // One inversion among 3x3 pairs: (failure -0.7 < success -0.6) -> AUC = 8/9... computed:
  auto t = separable();
  t[3].score = -0.7;  // failure now below one success (-0.6): 8 of 9 pairs ordered
  CHECK(roc_auc(t) == doctest::Approx(8.0 / 9.0));
}

TEST_CASE("the Wilson interval of 20 of 20 reaches down to 0.84 and stays inside [0, 1]") {
  const Interval all = wilson_interval(20, 20);
  CHECK(all.lo == doctest::Approx(0.8389).epsilon(1e-3));
  CHECK(all.hi == doctest::Approx(1.0));
  const Interval none = wilson_interval(0, 20);
  CHECK(none.lo == doctest::Approx(0.0));
  CHECK(none.hi == doctest::Approx(1.0 - 0.8389).epsilon(1e-3));
  const Interval half = wilson_interval(50, 100);  // symmetric about 0.5
  CHECK(half.lo + half.hi == doctest::Approx(1.0));
  CHECK(half.lo == doctest::Approx(0.4038).epsilon(1e-3));
  CHECK(std::isnan(wilson_interval(0, 0).lo));
  CHECK_THROWS_AS(wilson_interval(3, 2), EnsembleError);
}

TEST_CASE("the intervals of the paper's counts are Wilson's of each rate's own trials") {
  const MetricIntervals ci = metric_intervals({19, 4, 2, 15});
  CHECK(ci.system_success.lo == doctest::Approx(wilson_interval(38, 40).lo));
  CHECK(ci.autonomy.lo == doctest::Approx(wilson_interval(15, 19).lo));
  CHECK(ci.autonomy.hi == doctest::Approx(wilson_interval(15, 19).hi));
  CHECK(ci.baseline_success.hi == doctest::Approx(wilson_interval(19, 40).hi));
  CHECK_THROWS_AS(metric_intervals({-1, 0, 0, 0}), EnsembleError);
}

TEST_CASE(
    "DeLong's AUROC interval matches the hand computation and is a point for a separable set") {
  // Failures 3, 1; successes 2, 0: placements V10 = {1, 1/2}, V01 = {1/2, 1}, AUC 3/4,
  // variance 1/8 / 2 + 1/8 / 2, so AUC - 1.96 sqrt(1/8) and the upper bound clipped to 1.
  const std::vector<ScoredTrial> t{{3, true}, {1, true}, {2, false}, {0, false}};
  const Interval i = roc_auc_interval(t);
  CHECK(i.lo == doctest::Approx(0.75 - 1.96 * std::sqrt(0.125)));
  CHECK(i.hi == doctest::Approx(1.0));
  const Interval s = roc_auc_interval(separable());
  CHECK(s.lo == doctest::Approx(1.0));
  CHECK(s.hi == doctest::Approx(1.0));
  CHECK(std::isnan(roc_auc_interval({{1, true}, {0, false}, {2, false}}).lo));  // one failure
}

TEST_CASE("KL divergence of two known histograms matches the hand computation") {
  // P = (0.5, 0.5), Q = (0.25, 0.75): KL = 0.5 ln 2 + 0.5 ln(2/3) = 0.143841...
  CHECK(kl_divergence_counts({1, 1}, {1, 3}) == doctest::Approx(0.1438410362));
  CHECK(kl_divergence_counts({2, 2}, {2, 2}) == doctest::Approx(0.0));
  CHECK(std::isinf(kl_divergence_counts({1, 1}, {0, 2})));
  CHECK_THROWS_AS(kl_divergence_counts({1}, {1, 2}), EnsembleError);
}

TEST_CASE("sample KL is zero for equal samples and grows with separation") {
  std::vector<double> a{0, 1, 2, 3, 4}, b{0, 1, 2, 3, 4}, c{10, 11, 12, 13, 14};
  CHECK(kl_divergence(a, b, 5, 0.5) == doctest::Approx(0.0));
  CHECK(kl_divergence(a, c, 5, 0.5) > 1.0);
  CHECK_THROWS_AS(kl_divergence({}, a), EnsembleError);
}
