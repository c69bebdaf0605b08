// Spread against error: the per-sample aggregation (the loop's own aggregate()), its CSV and
// the rank statistics with their bootstrap intervals.
#include "tissueguard/train/spread.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>

#include "tissueguard/io/output.h"

namespace tissueguard::train {

namespace {

constexpr double kRadToDeg = 57.29577951308232;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// 1-based ranks, ties given their average rank.
std::vector<double> average_ranks(const std::vector<double>& x) {
  std::vector<std::size_t> order(x.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return x[a] < x[b]; });
  std::vector<double> rank(x.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && x[order[j + 1]] == x[order[i]]) ++j;
    const double r = 0.5 * static_cast<double>(i + j) + 1.0;
    for (std::size_t k = i; k <= j; ++k) rank[order[k]] = r;
    i = j + 1;
  }
  return rank;
}

double pearson(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = static_cast<double>(x.size());
  const double mx = std::accumulate(x.begin(), x.end(), 0.0) / n;
  const double my = std::accumulate(y.begin(), y.end(), 0.0) / n;
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
  }
  if (sxx <= 0 || syy <= 0) return kNaN;
  return sxy / std::sqrt(sxx * syy);
}

double percentile(std::vector<double> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const double at = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(at));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

std::vector<QuintileRow> quintiles(const std::vector<double>& score,
                                   const std::vector<double>& error,
                                   const std::vector<double>& spread, double threshold_mm) {
  std::vector<std::size_t> order(score.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  // Stable on ties so that equal scores keep the data's order, not the sort's whim.
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return score[a] < score[b]; });
  const std::size_t n = order.size(), per = n / 5;
  std::vector<QuintileRow> rows;
  for (std::size_t q = 0; q < 5; ++q) {
    const std::size_t lo = q * per, hi = q == 4 ? n : lo + per;
    QuintileRow r;
    r.samples = static_cast<long>(hi - lo);
    r.score_lo = score[order[lo]];
    r.score_hi = score[order[hi - 1]];
    std::vector<double> e, v;
    long above = 0;
    for (std::size_t k = lo; k < hi; ++k) {
      e.push_back(error[order[k]]);
      v.push_back(spread[order[k]]);
      above += error[order[k]] > threshold_mm;
    }
    r.mean_error_mm = std::accumulate(e.begin(), e.end(), 0.0) / static_cast<double>(e.size());
    r.median_error_mm = percentile(e, 0.5);
    r.above_fraction = static_cast<double>(above) / static_cast<double>(e.size());
    r.spread_spearman = e.size() >= 2 ? pearson(average_ranks(v), average_ranks(e)) : kNaN;
    rows.push_back(r);
  }
  return rows;
}

std::string number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

}  // namespace

std::vector<SpreadRow> spread_rows(const std::vector<SamplePredictions>& samples) {
  std::vector<SpreadRow> rows;
  rows.reserve(samples.size());
  for (const SamplePredictions& s : samples) {
    SpreadRow r;
    r.sample = s;
    r.estimate = aggregate(s.members);
    r.error_mm = (r.estimate.translation_mm - s.label_translation_mm).norm();
    r.rotation_error_deg = geodesic_angle_rad(r.estimate.rotation, s.label_rotation) * kRadToDeg;
    r.predicted_norm_mm = r.estimate.translation_mm.norm();
    rows.push_back(std::move(r));
  }
  return rows;
}

void write_spread_csv(const std::string& path, const std::vector<SpreadRow>& rows) {
  const std::size_t members = rows.empty() ? 0 : rows.front().sample.members.size();
  std::ostringstream out;
  out << "sample,label_x_mm,label_y_mm,label_z_mm";
  for (std::size_t m = 0; m < members; ++m)
    for (const char* f : {"x_mm", "y_mm", "z_mm", "rx_rad", "ry_rad", "rz_rad"})
      out << ",m" << m << "_" << f;
  out << ",error_mm,rotation_error_deg,var_p_mm2,var_r_rad,predicted_norm_mm\n";
  for (const SpreadRow& r : rows) {
    if (r.sample.members.size() != members)
      throw ModelError(path + ": sample " + std::to_string(r.sample.index) + " has " +
                       std::to_string(r.sample.members.size()) + " members, the first has " +
                       std::to_string(members));
    out << r.sample.index;
    for (int c = 0; c < 3; ++c) out << "," << number(r.sample.label_translation_mm[c]);
    for (const MemberPrediction& m : r.sample.members) {
      // The rotation as a rotation vector (axis times angle): three numbers, zero for none.
      const Eigen::AngleAxisd aa(m.rotation);
      const Eigen::Vector3d rv = aa.axis() * aa.angle();
      for (int c = 0; c < 3; ++c) out << "," << number(m.translation_mm[c]);
      for (int c = 0; c < 3; ++c) out << "," << number(rv[c]);
    }
    out << "," << number(r.error_mm) << "," << number(r.rotation_error_deg) << ","
        << number(r.estimate.var_position_mm2) << "," << number(r.estimate.var_rotation_rad) << ","
        << number(r.predicted_norm_mm) << "\n";
  }
  io::write_file(path, out.str());
}

double spearman(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size() || x.size() < 2)
    throw std::invalid_argument("spearman: lists of " + std::to_string(x.size()) + " and " +
                                std::to_string(y.size()) + " values");
  return pearson(average_ranks(x), average_ranks(y));
}

double auroc(const std::vector<double>& score, const std::vector<bool>& positive) {
  if (score.size() != positive.size())
    throw std::invalid_argument("auroc: " + std::to_string(score.size()) + " scores for " +
                                std::to_string(positive.size()) + " labels");
  const std::vector<double> rank = average_ranks(score);
  double pos_rank = 0, pos = 0;
  for (std::size_t i = 0; i < score.size(); ++i)
    if (positive[i]) pos_rank += rank[i], pos += 1;
  const double neg = static_cast<double>(score.size()) - pos;
  if (pos == 0 || neg == 0) return kNaN;
  return (pos_rank - pos * (pos + 1) / 2) / (pos * neg);
}

SpreadSummary summarise_spread(const std::vector<SpreadRow>& rows, double threshold_mm,
                               int resamples, std::uint64_t seed) {
  if (rows.size() < 5)
    throw std::invalid_argument("spread summary: " + std::to_string(rows.size()) +
                                " samples, need at least 5 (one per quintile)");
  if (!(threshold_mm > 0))
    throw std::invalid_argument("spread summary: the error threshold must be positive");
  const std::size_t n = rows.size();
  std::vector<double> error(n), spread(n), predicted(n);
  std::vector<bool> above(n);
  SpreadSummary s;
  s.samples = static_cast<long>(n);
  s.threshold_mm = threshold_mm;
  s.resamples = resamples;
  for (std::size_t i = 0; i < n; ++i) {
    error[i] = rows[i].error_mm;
    spread[i] = rows[i].estimate.var_position_mm2;
    predicted[i] = rows[i].predicted_norm_mm;
    above[i] = error[i] > threshold_mm;
    s.above += above[i];
  }
  const std::vector<double>* scores[3] = {&spread, &predicted, &error};
  ScoreSummary* out[3] = {&s.spread, &s.predicted, &s.oracle};
  for (int k = 0; k < 3; ++k) {
    out[k]->spearman.value = spearman(*scores[k], error);
    out[k]->auroc.value = auroc(*scores[k], above);
    out[k]->quintiles = quintiles(*scores[k], error, spread, threshold_mm);
  }
  s.spearman_gain.value = s.spread.spearman.value - s.predicted.spearman.value;
  s.auroc_gain.value = s.spread.auroc.value - s.predicted.auroc.value;
  // Percentile bootstrap over samples; both scores see the same resample, so the gain's
  // interval is paired.
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, n - 1);
  std::vector<double> rho[2], area[2], rho_gain, area_gain;
  std::vector<double> e(n), sc[2];
  std::vector<bool> a(n);
  sc[0].resize(n), sc[1].resize(n);
  for (int b = 0; b < resamples; ++b) {
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t j = pick(rng);
      e[i] = error[j], a[i] = above[j], sc[0][i] = spread[j], sc[1][i] = predicted[j];
    }
    for (int k = 0; k < 2; ++k) {
      rho[k].push_back(spearman(sc[k], e));
      area[k].push_back(auroc(sc[k], a));
    }
    rho_gain.push_back(rho[0].back() - rho[1].back());
    area_gain.push_back(area[0].back() - area[1].back());
  }
  auto bounds = [](Interval& iv, const std::vector<double>& v) {
    iv.lo = percentile(v, 0.025);
    iv.hi = percentile(v, 0.975);
  };
  for (int k = 0; k < 2; ++k) {
    bounds(out[k]->spearman, rho[k]);
    bounds(out[k]->auroc, area[k]);
  }
  bounds(s.spearman_gain, rho_gain);
  bounds(s.auroc_gain, area_gain);
  // The oracle ranks the error perfectly on every resample.
  s.oracle.spearman.lo = s.oracle.spearman.hi = s.oracle.spearman.value;
  s.oracle.auroc.lo = s.oracle.auroc.hi = s.oracle.auroc.value;
  return s;
}

std::string format_spread_summary(const SpreadSummary& s) {
  std::ostringstream out;
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "%ld samples, %ld (%.1f %%) with the ensemble's error above %g mm; 95 %% "
                "intervals from %d bootstrap resamples\n\n",
                s.samples, s.above, 100.0 * static_cast<double>(s.above) / s.samples,
                s.threshold_mm, s.resamples);
  out << buf;
  out << "| score | Spearman with error | AUROC for error > " << number(s.threshold_mm)
      << " mm |\n|---|---|---|\n";
  const char* names[3] = {"Var_p (spread) [mm^2]", "norm(p-hat) (trivial) [mm]", "error (oracle)"};
  const ScoreSummary* sums[3] = {&s.spread, &s.predicted, &s.oracle};
  for (int k = 0; k < 3; ++k) {
    std::snprintf(buf, sizeof buf, "| %s | %.3f [%.3f, %.3f] | %.3f [%.3f, %.3f] |\n", names[k],
                  sums[k]->spearman.value, sums[k]->spearman.lo, sums[k]->spearman.hi,
                  sums[k]->auroc.value, sums[k]->auroc.lo, sums[k]->auroc.hi);
    out << buf;
  }
  std::snprintf(buf, sizeof buf,
                "| Var_p minus norm(p-hat) | %+.3f [%+.3f, %+.3f] | %+.3f [%+.3f, %+.3f] |\n",
                s.spearman_gain.value, s.spearman_gain.lo, s.spearman_gain.hi, s.auroc_gain.value,
                s.auroc_gain.lo, s.auroc_gain.hi);
  out << buf;
  for (int k = 0; k < 3; ++k) {
    out << "\nby " << names[k] << " quintile:\n\n| quintile | score range | samples | mean error "
        << "[mm] | median error [mm] | error > " << number(s.threshold_mm)
        << " mm | Spearman of Var_p with error within |\n|---|---|---|---|---|---|---|\n";
    for (std::size_t q = 0; q < sums[k]->quintiles.size(); ++q) {
      const QuintileRow& r = sums[k]->quintiles[q];
      std::snprintf(buf, sizeof buf, "| %zu | %.4g-%.4g | %ld | %.2f | %.2f | %.1f %% | %.3f |\n",
                    q + 1, r.score_lo, r.score_hi, r.samples, r.mean_error_mm, r.median_error_mm,
                    100.0 * r.above_fraction, r.spread_spearman);
      out << buf;
    }
  }
  return out.str();
}

}  // namespace tissueguard::train
