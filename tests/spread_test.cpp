// Spread against error (app/train spread.h): the rank statistics on cases with a known
// answer, the per-sample rows against the meta-policy's aggregate, the CSV, and the
// validator's per-sample predictions.
#include "tissueguard/train/spread.h"

#include <doctest/doctest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "policy_test_support.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/dataset.h"
#include "tissueguard/io/output.h"
#include "tissueguard/train/trainer.h"

using namespace tissueguard;
using namespace tissueguard::train;

namespace {

// A sample whose members predict label + shared + their own noise (translation only).
SamplePredictions fake_sample(std::size_t index, const Eigen::Vector3d& label,
                              const Eigen::Vector3d& shared, double member_sigma_mm, int members,
                              std::mt19937_64& rng) {
  std::normal_distribution<double> unit(0.0, 1.0);
  SamplePredictions s;
  s.index = index;
  s.label_translation_mm = label;
  for (int m = 0; m < members; ++m) {
    MemberPrediction p;
    p.translation_mm =
        label + shared + member_sigma_mm * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
    s.members.push_back(p);
  }
  return s;
}

Eigen::Vector3d random_direction(std::mt19937_64& rng) {
  std::normal_distribution<double> unit(0.0, 1.0);
  return Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
}

}  // namespace

TEST_CASE("Spearman's correlation matches hand-computed values, ties at their average rank") {
  // Ranks 1..5 against 2,1,4,3,5: sum d^2 = 4, rho = 1 - 6 * 4 / (5 * 24) = 0.8.
  CHECK(spearman({1, 2, 3, 4, 5}, {2, 1, 4, 3, 5}) == doctest::Approx(0.8));
  // Monotone but not linear is still 1; reversed is -1.
  CHECK(spearman({1, 2, 3, 4}, {1, 10, 100, 1000}) == doctest::Approx(1.0));
  CHECK(spearman({1, 2, 3, 4}, {4, 3, 2, 1}) == doctest::Approx(-1.0));
  // x ranks 1.5, 1.5, 3 against 1, 2, 3: 1.5 / sqrt(1.5 * 2).
  CHECK(spearman({1, 1, 2}, {1, 2, 3}) == doctest::Approx(1.5 / std::sqrt(3.0)));
  CHECK(std::isnan(spearman({1, 1, 1}, {1, 2, 3})));
  CHECK_THROWS_AS(spearman({1, 2}, {1, 2, 3}), std::invalid_argument);
}

TEST_CASE("the AUROC is the share of positive-negative pairs the score orders, ties half") {
  // Positives 0.35 and 0.8 against negatives 0.1 and 0.4: 3 of 4 pairs ordered.
  CHECK(auroc({0.1, 0.4, 0.35, 0.8}, {false, false, true, true}) == doctest::Approx(0.75));
  CHECK(auroc({1, 1, 1, 1}, {false, true, false, true}) == doctest::Approx(0.5));
  CHECK(auroc({3, 2, 1}, {true, false, false}) == doctest::Approx(1.0));
  CHECK(std::isnan(auroc({1, 2}, {true, true})));
  CHECK_THROWS_AS(auroc({1, 2}, {true}), std::invalid_argument);
}

TEST_CASE("a row's spread is the meta-policy's Var_p and its error is the members' mean's") {
  SamplePredictions s;
  s.label_translation_mm = Eigen::Vector3d(1, 0, 1);
  MemberPrediction a, b;
  a.translation_mm = Eigen::Vector3d(0, 0, 0);
  b.translation_mm = Eigen::Vector3d(2, 0, 0);
  b.rotation = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  s.members = {a, b};
  const auto rows = spread_rows({s});
  REQUIRE(rows.size() == 1);
  // p-hat = (1, 0, 0): Var_p = mean |p_i - p-hat|^2 = 1 mm^2, error |p-hat - p| = 1 mm.
  CHECK(rows[0].estimate.var_position_mm2 ==
        doctest::Approx(aggregate(s.members).var_position_mm2));
  CHECK(rows[0].estimate.var_position_mm2 == doctest::Approx(1.0));
  CHECK(rows[0].error_mm == doctest::Approx(1.0));
  CHECK(rows[0].predicted_norm_mm == doctest::Approx(1.0));
  // R-hat is the half turn, 0.1 rad from the identity label.
  CHECK(rows[0].rotation_error_deg == doctest::Approx(0.1 * 57.29577951308232).epsilon(1e-6));
  s.members = {a};
  CHECK_THROWS_AS(spread_rows({s}), EnsembleError);
}

TEST_CASE("a spread that grows with the members' noise ranks the error above the trivial score") {
  // Each sample its own noise level: the mean's error and the spread both grow with it, the
  // label's length (what |p-hat| sees) does not.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> sigma(0.1, 5.0), length(0.0, 20.0);
  std::vector<SamplePredictions> samples;
  for (std::size_t i = 0; i < 2000; ++i)
    samples.push_back(fake_sample(i, length(rng) * random_direction(rng), Eigen::Vector3d::Zero(),
                                  sigma(rng), 5, rng));
  const SpreadSummary s = summarise_spread(spread_rows(samples), 3.0, 200, 5);
  CHECK(s.samples == 2000);
  CHECK(s.above > 100);
  CHECK(s.spread.spearman.value > 0.5);
  CHECK(s.spread.spearman.lo > 0.4);
  CHECK(s.spread.spearman.lo <= s.spread.spearman.value);
  CHECK(s.spread.spearman.hi >= s.spread.spearman.value);
  CHECK(s.spread.auroc.value > 0.8);
  CHECK(std::abs(s.predicted.spearman.value) < 0.1);
  CHECK(s.spearman_gain.lo > 0.3);
  CHECK(s.auroc_gain.lo > 0.2);
  // The oracle is the ceiling; its top quintile holds the largest errors.
  CHECK(s.oracle.spearman.value == doctest::Approx(1.0));
  CHECK(s.oracle.auroc.value == doctest::Approx(1.0));
  REQUIRE(s.spread.quintiles.size() == 5);
  CHECK(s.spread.quintiles[4].mean_error_mm > 3 * s.spread.quintiles[0].mean_error_mm);
  CHECK(s.oracle.quintiles[4].mean_error_mm >= s.spread.quintiles[4].mean_error_mm);
  // Within each |p-hat| quintile the spread still orders the error: it says more than the
  // move's length.
  for (const auto& q : s.predicted.quintiles) CHECK(q.spread_spearman > 0.4);
  // The same seed gives the same intervals.
  const SpreadSummary again = summarise_spread(spread_rows(samples), 3.0, 200, 5);
  CHECK(again.spread.spearman.lo == s.spread.spearman.lo);
  CHECK(again.auroc_gain.hi == s.auroc_gain.hi);
}

TEST_CASE("a spread blind to a shared error correlates with nothing, and |p-hat| wins") {
  // The members agree (the same small noise everywhere) and are wrong together by 20 % of
  // the move: the error follows the move's length, the spread does not.
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> length(0.5, 20.0);
  std::vector<SamplePredictions> samples;
  for (std::size_t i = 0; i < 2000; ++i) {
    const Eigen::Vector3d label = length(rng) * random_direction(rng);
    samples.push_back(
        fake_sample(i, label, 0.2 * label.norm() * random_direction(rng), 0.3, 5, rng));
  }
  const SpreadSummary s = summarise_spread(spread_rows(samples), 3.0, 200, 5);
  CHECK(std::abs(s.spread.spearman.value) < 0.1);
  // The interval is narrow about zero (whether it covers zero exactly is the 5 % of chance).
  CHECK(s.spread.spearman.lo > -0.15);
  CHECK(s.spread.spearman.hi < 0.15);
  CHECK(std::abs(s.spread.auroc.value - 0.5) < 0.06);
  CHECK(s.predicted.spearman.value > 0.8);
  CHECK(s.spearman_gain.hi < 0.0);
  // Flat by spread quintile: no quintile's mean error twice another's.
  for (const auto& q : s.spread.quintiles)
    CHECK(q.mean_error_mm < 1.5 * s.spread.quintiles[0].mean_error_mm);
  for (const auto& q : s.predicted.quintiles) CHECK(std::abs(q.spread_spearman) < 0.2);
}

TEST_CASE("quintiles cut the samples ordered by the score into five groups, the last the rest") {
  std::vector<SamplePredictions> samples;
  std::mt19937_64 rng(1);
  for (std::size_t i = 0; i < 12; ++i)
    // Spread and error both grow with i: members at +-(i+1) mm about a label at the origin,
    // shifted by (i+1) mm so the mean is off by i+1.
    samples.push_back(fake_sample(i, Eigen::Vector3d::Zero(),
                                  Eigen::Vector3d(static_cast<double>(i + 1), 0, 0), 0.0, 2, rng));
  auto rows = spread_rows(samples);
  for (std::size_t i = 0; i < rows.size(); ++i)
    rows[i].estimate.var_position_mm2 = static_cast<double>(i);
  const SpreadSummary s = summarise_spread(rows, 5.5);
  REQUIRE(s.spread.quintiles.size() == 5);
  CHECK(s.spread.quintiles[0].samples == 2);
  CHECK(s.spread.quintiles[4].samples == 4);
  CHECK(s.spread.quintiles[0].mean_error_mm == doctest::Approx(1.5));
  CHECK(s.spread.quintiles[0].score_lo == 0.0);
  CHECK(s.spread.quintiles[0].score_hi == 1.0);
  CHECK(s.spread.quintiles[4].median_error_mm == doctest::Approx(10.5));
  CHECK(s.spread.quintiles[2].above_fraction == doctest::Approx(0.5));  // errors 5 and 6
  CHECK(s.above == 7);                                                  // errors 6 to 12
  CHECK_THROWS_AS(summarise_spread({rows.begin(), rows.begin() + 4}, 3.0), std::invalid_argument);
  CHECK_THROWS_AS(summarise_spread(rows, 0.0), std::invalid_argument);
  const std::string text = format_spread_summary(s);
  CHECK(text.find("norm(p-hat) (trivial)") != std::string::npos);
  CHECK(text.find("AUROC for error > 5.5 mm") != std::string::npos);
}

TEST_CASE("the spread CSV holds a header and one row per sample with each member's prediction") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("tg_spread_csv_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::mt19937_64 rng(2);
  std::vector<SamplePredictions> samples;
  for (std::size_t i = 0; i < 3; ++i)
    samples.push_back(
        fake_sample(i + 7, Eigen::Vector3d(1, 2, 3), Eigen::Vector3d::Zero(), 1.0, 3, rng));
  samples[1].members[2].rotation =
      Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const auto rows = spread_rows(samples);
  const std::string path = (dir / "spread.csv").string();
  write_spread_csv(path, rows);
  std::ifstream in(path);
  std::string header, line;
  std::getline(in, header);
  CHECK(header.rfind("sample,label_x_mm,label_y_mm,label_z_mm,m0_x_mm,", 0) == 0);
  CHECK(header.find("m2_rz_rad") != std::string::npos);
  CHECK(header.find("m3_") == std::string::npos);
  std::vector<std::vector<std::string>> cells;
  while (std::getline(in, line)) {
    std::vector<std::string> c;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) c.push_back(cell);
    cells.push_back(c);
  }
  REQUIRE(cells.size() == 3);
  const std::size_t columns = 4 + 3 * 6 + 5;
  REQUIRE(cells[1].size() == columns);
  CHECK(cells[1][0] == "8");
  // Member 2's rotation vector of sample 1: 0.25 rad about y.
  CHECK(std::stod(cells[1][4 + 2 * 6 + 4]) == doctest::Approx(0.25));
  CHECK(std::stod(cells[1][4 + 2 * 6 + 3]) == doctest::Approx(0.0));
  CHECK(std::stod(cells[2][columns - 3]) == doctest::Approx(rows[2].estimate.var_position_mm2));
  CHECK(std::stod(cells[0][columns - 5]) == doctest::Approx(rows[0].error_mm));
  CHECK_THROWS_AS(write_spread_csv((dir / "absent" / "x.csv").string(), rows), io::OutputError);
  std::vector<SpreadRow> mixed = rows;
  mixed[2].sample.members.pop_back();
  CHECK_THROWS_AS(write_spread_csv((dir / "mixed.csv").string(), mixed), ModelError);
  fs::remove_all(dir);
}

TEST_CASE("the validator keeps each test sample's member predictions, and they give its figures") {
  namespace fs = std::filesystem;
  const fs::path root =
      fs::temp_directory_path() / ("tg_spread_validate_" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "data");
  const std::string shard = (root / "data" / "shard-0000-of-0001.tgds").string();
  {
    io::DatasetWriter w(shard, 300, 4);
    std::mt19937 rng(3);
    for (int i = 0; i < 24; ++i)
      w.write(io::synthetic_rigid_sample(
          test::slab_input(300, 4, 1000u + static_cast<unsigned>(i)).current,
          static_cast<std::uint64_t>(i), rng));
    w.flush();
  }
  TrainOptions t;
  t.data = shard;
  t.out = (root / "ensemble").string();
  t.members = 3;
  t.arch = policy::lite_architecture();
  t.hp.epochs = 1;
  t.hp.batch = 8;
  t.hp.validation_fraction = 0.25;
  train_ensemble(t);
  ValidateOptions vo;
  vo.data = shard;
  vo.ensemble = t.out;
  vo.test_set = true;
  vo.write = false;
  CHECK(validate_ensemble(vo).samples.empty());  // only when asked
  vo.keep_predictions = true;
  const ValidateReport r = validate_ensemble(vo);
  REQUIRE(r.samples.size() == 24);
  CHECK(r.samples[5].index == 5);
  CHECK(r.samples[5].members.size() == 3);
  const auto rows = spread_rows(r.samples);
  double pos = 0, rot = 0, zero = 0;
  for (const SpreadRow& row : rows) {
    pos += row.error_mm;
    rot += row.rotation_error_deg;
    zero += row.sample.label_translation_mm.norm();
    CHECK(row.estimate.var_position_mm2 > 0.0);  // members of different seeds disagree
  }
  CHECK(pos / 24 == doctest::Approx(r.validation.ensemble_position_mm).epsilon(1e-4));
  CHECK(rot / 24 == doctest::Approx(r.validation.ensemble_rotation_deg).epsilon(1e-3));
  CHECK(zero / 24 == doctest::Approx(r.validation.trivial_position_mm).epsilon(1e-5));
  fs::remove_all(root);
}
