#include "tissueguard/core/calibration.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "tissueguard/core/error.h"

namespace tissueguard {

namespace {
double ratio(int num, int den) {
  return den == 0 ? std::numeric_limits<double>::quiet_NaN()
                  : static_cast<double>(num) / static_cast<double>(den);
}
}  // namespace

Metrics compute_metrics(const Confusion& c) {
  if (c.tp < 0 || c.fp < 0 || c.fn < 0 || c.tn < 0)
    throw EnsembleError("confusion counts must not be negative");
  Metrics m;
  const int n = c.total();
  m.accuracy = ratio(c.tp + c.tn, n);
  m.fpr = ratio(c.fp, c.fp + c.tn);
  m.fnr = ratio(c.fn, c.fn + c.tp);
  m.system_success = n == 0 ? std::numeric_limits<double>::quiet_NaN() : 1.0 - ratio(c.fn, n);
  m.autonomy = ratio(c.tn, c.tn + c.fp);
  m.baseline_success = ratio(c.fp + c.tn, n);
  return m;
}

Confusion confusion_at(const std::vector<ScoredTrial>& trials, double threshold) {
  Confusion c;
  for (const auto& t : trials) {
    const bool request = t.score > threshold;
    if (request && t.failed) ++c.tp;
    else if (request && !t.failed) ++c.fp;
    else if (!request && t.failed) ++c.fn;
    else ++c.tn;
  }
  return c;
}

std::vector<SweepPoint> sweep_thresholds(const std::vector<ScoredTrial>& trials,
                                         double p_fail_fp) {
  std::vector<double> scores;
  for (const auto& t : trials) {
    if (!std::isfinite(t.score)) throw EnsembleError("calibration: non-finite trial score");
    scores.push_back(t.score);
  }
  std::sort(scores.begin(), scores.end());
  scores.erase(std::unique(scores.begin(), scores.end()), scores.end());
  std::vector<double> cuts;
  if (scores.empty()) return {};
  const double span = std::max(1e-9, scores.back() - scores.front());
  cuts.push_back(scores.front() - 0.05 * span);  // request everything
  for (std::size_t i = 0; i + 1 < scores.size(); ++i) cuts.push_back(0.5 * (scores[i] + scores[i + 1]));
  cuts.push_back(scores.back() + 0.05 * span);   // request nothing
  std::vector<SweepPoint> out;
  for (double th : cuts) {
    SweepPoint p;
    p.threshold = th;
    p.confusion = confusion_at(trials, th);
    const Confusion& c = p.confusion;
    p.fpr = ratio(c.fp, c.fp + c.tn);
    p.fnr = ratio(c.fn, c.fn + c.tp);
    p.cost = c.fn + p_fail_fp * c.fp;
    out.push_back(p);
  }
  return out;
}

SweepPoint calibrate_cost(const std::vector<ScoredTrial>& trials, double p_fail_fp) {
  if (trials.empty()) throw EnsembleError("calibration needs at least one trial");
  if (!(p_fail_fp >= 0 && p_fail_fp <= 1))
    throw EnsembleError("P(failure|FP) must be in [0, 1]");
  auto sweep = sweep_thresholds(trials, p_fail_fp);
  SweepPoint best = sweep.front();
  for (const auto& p : sweep)
    if (p.cost <= best.cost) best = p;  // later = larger threshold wins ties: fewer requests
  return best;
}

SweepPoint calibrate_budget(const std::vector<ScoredTrial>& trials, double budget) {
  if (trials.empty()) throw EnsembleError("calibration needs at least one trial");
  if (!(budget >= 0 && budget <= 1)) throw EnsembleError("budget must be in [0, 1]");
  auto sweep = sweep_thresholds(trials, 0.0);
  const double n = static_cast<double>(trials.size());
  std::optional<SweepPoint> best;
  for (const auto& p : sweep) {
    const double rate = (p.confusion.tp + p.confusion.fp) / n;
    if (rate > budget + 1e-12) continue;
    if (!best || p.confusion.fn < best->confusion.fn) best = p;  // first (lowest) wins ties
  }
  return best ? *best : sweep.back();
}

std::optional<double> conformal_threshold(const std::vector<ScoredTrial>& trials, double alpha) {
  if (!(alpha > 0 && alpha < 1)) throw EnsembleError("alpha must be in (0, 1)");
  std::vector<double> fail;
  for (const auto& t : trials)
    if (t.failed) fail.push_back(t.score);
  const std::size_t n = fail.size();
  // Requests go to scores > threshold. Missing a failure means its score <= threshold.
  // Putting the threshold just below the k-th smallest failure score, k = floor(alpha(n+1)),
  // misses a new exchangeable failure with probability <= k/(n+1) <= alpha. Equivalently,
  // the ceil((n+1)(1-alpha))-th smallest of the negated scores, the usual split-conformal
  // quantile.
  const auto k = static_cast<std::size_t>(std::floor(alpha * static_cast<double>(n + 1) + 1e-12));
  if (k == 0 || n == 0) return std::nullopt;
  std::sort(fail.begin(), fail.end());
  const double kth = fail[std::min(k, n) - 1];
  return std::nextafter(kth, -std::numeric_limits<double>::infinity());
}

double roc_auc(const std::vector<ScoredTrial>& trials) {
  double pos = 0, neg = 0, wins = 0;
  for (const auto& a : trials) {
    if (!a.failed) continue;
    pos += 1;
    for (const auto& b : trials) {
      if (b.failed) continue;
      if (a.score > b.score) wins += 1;
      else if (a.score == b.score) wins += 0.5;
    }
  }
  for (const auto& b : trials) neg += b.failed ? 0 : 1;
  if (pos == 0 || neg == 0) return std::numeric_limits<double>::quiet_NaN();
  return wins / (pos * neg);
}

Interval wilson_interval(int k, int n, double z) {
  if (k < 0 || k > n)
    throw EnsembleError("wilson_interval: " + std::to_string(k) + " of " + std::to_string(n));
  if (n == 0)
    return {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  const double p = static_cast<double>(k) / n, z2 = z * z;
  const double centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
  const double half = z * std::sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / (1.0 + z2 / n);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

MetricIntervals metric_intervals(const Confusion& c, double z) {
  (void)compute_metrics(c);  // the same check of the counts
  const int n = c.total();
  return {wilson_interval(n - c.fn, n, z), wilson_interval(c.tn, c.tn + c.fp, z),
          wilson_interval(c.fp + c.tn, n, z)};
}

Interval roc_auc_interval(const std::vector<ScoredTrial>& trials, double z) {
  std::vector<double> pos, neg;
  for (const auto& t : trials) (t.failed ? pos : neg).push_back(t.score);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (pos.size() < 2 || neg.size() < 2) return {nan, nan};
  auto psi = [](double a, double b) { return a > b ? 1.0 : a == b ? 0.5 : 0.0; };
  std::vector<double> v10(pos.size(), 0.0), v01(neg.size(), 0.0);
  for (std::size_t i = 0; i < pos.size(); ++i)
    for (std::size_t j = 0; j < neg.size(); ++j) {
      const double s = psi(pos[i], neg[j]);
      v10[i] += s / static_cast<double>(neg.size());
      v01[j] += s / static_cast<double>(pos.size());
    }
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
  };
  auto variance = [&mean](const std::vector<double>& v) {
    const double m = mean(v);
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return s / static_cast<double>(v.size() - 1);
  };
  const double auc = mean(v10);
  const double se = std::sqrt(variance(v10) / static_cast<double>(pos.size()) +
                              variance(v01) / static_cast<double>(neg.size()));
  return {std::max(0.0, auc - z * se), std::min(1.0, auc + z * se)};
}

std::vector<RocPoint> roc_curve(const std::vector<ScoredTrial>& trials) {
  std::vector<RocPoint> out;
  for (const auto& p : sweep_thresholds(trials, 0.0)) {
    const Confusion& c = p.confusion;
    out.push_back({ratio(c.fp, c.fp + c.tn), ratio(c.tp, c.tp + c.fn)});
  }
  std::sort(out.begin(), out.end(), [](const RocPoint& a, const RocPoint& b) {
    return a.fpr < b.fpr || (a.fpr == b.fpr && a.tpr < b.tpr);
  });
  return out;
}

double kl_divergence_counts(const std::vector<double>& p_counts,
                            const std::vector<double>& q_counts, double smoothing) {
  if (p_counts.size() != q_counts.size() || p_counts.empty())
    throw EnsembleError("KL: histograms must have the same, non-zero number of bins");
  double sp = 0, sq = 0;
  for (std::size_t i = 0; i < p_counts.size(); ++i) {
    if (p_counts[i] < 0 || q_counts[i] < 0) throw EnsembleError("KL: negative count");
    sp += p_counts[i] + smoothing;
    sq += q_counts[i] + smoothing;
  }
  if (sp <= 0 || sq <= 0) throw EnsembleError("KL: empty histogram");
  double kl = 0;
  for (std::size_t i = 0; i < p_counts.size(); ++i) {
    const double p = (p_counts[i] + smoothing) / sp;
    const double q = (q_counts[i] + smoothing) / sq;
    if (p == 0) continue;
    if (q == 0) return std::numeric_limits<double>::infinity();
    kl += p * std::log(p / q);
  }
  return kl;
}

double kl_divergence(const std::vector<double>& p_sample, const std::vector<double>& q_sample,
                     int bins, double smoothing) {
  if (p_sample.empty() || q_sample.empty()) throw EnsembleError("KL: empty sample");
  if (bins < 1) throw EnsembleError("KL: bins must be >= 1");
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (double v : p_sample) lo = std::min(lo, v), hi = std::max(hi, v);
  for (double v : q_sample) lo = std::min(lo, v), hi = std::max(hi, v);
  if (!std::isfinite(lo) || !std::isfinite(hi)) throw EnsembleError("KL: non-finite value");
  const double width = hi > lo ? (hi - lo) / bins : 1.0;
  auto hist = [&](const std::vector<double>& s) {
    std::vector<double> h(bins, 0.0);
    for (double v : s) {
      int b = static_cast<int>((v - lo) / width);
      h[std::clamp(b, 0, bins - 1)] += 1.0;
    }
    return h;
  };
  return kl_divergence_counts(hist(p_sample), hist(q_sample), smoothing);
}

}  // namespace tissueguard
