// Two runs of the same worlds compared: the detection goals' paired differences, the
// matching of worlds, and the page written from the comparison.
#include "tissueguard/run/compare.h"

#include <doctest/doctest.h>

#include <string>
#include <vector>

#include "tissueguard/core/error.h"

using nlohmann::json;
using tissueguard::run::TrialResult;

namespace {

// 10 gross failures (nodes 8 mm off) and 10 clear successes (1 mm), the first `gross_early`
// gross failures handed over at t = 1 with a surgeon who finishes.
std::vector<TrialResult> run_of(int gross_early) {
  std::vector<TrialResult> rs;
  for (int i = 0; i < 20; ++i) {
    TrialResult r;
    r.group = "g";
    r.seed = 100 + i;
    r.alone_steps = 5;
    const bool gross = i < 10;
    r.alone_node_distance_mm = gross ? 8.0 : 1.0;
    r.alone_success = !gross;
    r.alone_distance_mm = gross ? 6.0 : 0.8;
    r.system_success = r.alone_success;
    if (gross && i < gross_early) {
      r.requested = true;
      r.requested_at_step = 1;
      r.surgeon_node_distance_mm = 0.5;
      r.system_success = true;
    }
    rs.push_back(r);
  }
  return rs;
}

const json& goal_row(const json& c, int i) { return c["goals"][static_cast<std::size_t>(i)]; }

}  // namespace

TEST_CASE("a comparison gives each goal of both runs and the paired difference's interval") {
  const json c = tissueguard::run::compare_runs(run_of(4), run_of(10));
  CHECK(c["trials"] == 20);
  const json& gross = goal_row(c, 0);
  CHECK(gross["a"].get<double>() == doctest::Approx(0.4));
  CHECK(gross["b"].get<double>() == doctest::Approx(1.0));
  CHECK(gross["difference"].get<double>() == doctest::Approx(0.6));
  REQUIRE(gross["difference_ci95"].is_array());
  CHECK(gross["difference_ci95"][0].get<double>() > 0.0);  // 6 of 10 more: clearly above zero
  CHECK(gross["difference_ci95"][1].get<double>() <= 1.0);
  CHECK(gross["met"] == json::array({false, true}));
  // System success on the nodes: 14 of 20 against 20 of 20.
  CHECK(goal_row(c, 2)["a"].get<double>() == doctest::Approx(0.7));
  CHECK(goal_row(c, 2)["b"].get<double>() == doctest::Approx(1.0));
  CHECK(c["goals_met"] == json::array({2, 4}));
  // The camera's measured system success moves with it; the policy alone's does not.
  CHECK(c["camera"][0]["difference"].get<double>() == doctest::Approx(0.0));
  CHECK(c["camera"][1]["difference"].get<double>() == doctest::Approx(0.3));
}

TEST_CASE("a run compared with itself differs by nothing, with an interval of zero width") {
  const json c = tissueguard::run::compare_runs(run_of(4), run_of(4));
  for (const auto& r : c["goals"]) {
    CHECK(r["difference"].get<double>() == doctest::Approx(0.0));
    CHECK(r["difference_ci95"][0].get<double>() == doctest::Approx(0.0));
    CHECK(r["difference_ci95"][1].get<double>() == doctest::Approx(0.0));
  }
}

TEST_CASE("the worlds are matched by group and seed whatever their order") {
  std::vector<TrialResult> b = run_of(10);
  std::reverse(b.begin(), b.end());
  const json c = tissueguard::run::compare_runs(run_of(4), b);
  CHECK(goal_row(c, 0)["difference"].get<double>() == doctest::Approx(0.6));
}

TEST_CASE("runs of other worlds are refused naming the world, calibration and oracle rows aside") {
  std::vector<TrialResult> b = run_of(4);
  b[3].seed = 999;
  CHECK_THROWS_WITH_AS(tissueguard::run::compare_runs(run_of(4), b),
                       doctest::Contains("g seed 103"), tissueguard::FormatError);
  // Rows outside the held-out detection trials are not worlds to match.
  std::vector<TrialResult> a = run_of(4);
  TrialResult cal = a[0], oracle = a[0];
  cal.calibration = true;
  cal.seed = 5000;
  oracle.kind = "oracle";
  oracle.seed = 6000;
  a.push_back(cal);
  a.push_back(oracle);
  CHECK(tissueguard::run::compare_runs(a, run_of(4))["trials"] == 20);
  CHECK_THROWS_AS(tissueguard::run::compare_runs({cal}, {cal}), tissueguard::FormatError);
}

TEST_CASE("the comparison page names both runs and shows every goal with its difference") {
  const json c = tissueguard::run::compare_runs(run_of(4), run_of(10));
  const std::string md = tissueguard::run::comparison_markdown(c, "runs/a", "runs/b");
  CHECK(md.find("# runs/a against runs/b") != std::string::npos);
  CHECK(md.find("| gross failures handed over by step 2 ≥ 0.80 | 0.400 | 1.000 | +0.600 [") !=
        std::string::npos);
  CHECK(md.find("Goals met: 2 of 4 (runs/a), 4 of 4 (runs/b).") != std::string::npos);
  CHECK(md.find("| trivial: ") != std::string::npos);  // the early scores' baselines beside
}
