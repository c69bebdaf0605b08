// The results page of an eval run: written from the run's summary.json and table.md with the
// figures beside it; a key of the summary that is missing or renamed is an error naming the
// file and the key, and leaves the docs as they were.
#include "tissueguard/run/report.h"

#include <doctest/doctest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tissueguard/core/error.h"
#include "tissueguard/run/evaluation.h"

using nlohmann::json;
using tissueguard::run::TrialResult;
namespace fs = std::filesystem;

namespace {
std::string text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A run of eight trials, half of them calibration, one failure in each half.
fs::path write_sample_run(const fs::path& dir, bool ground_truth = false) {
  std::vector<TrialResult> rs;
  for (int k = 0; k < 8; ++k) {
    TrialResult r;
    r.group = k < 4 ? "calibration-in" : "in-distribution";
    r.calibration = k < 4;
    r.scenario = "s.yaml";
    r.seed = k;
    r.alone_success = k % 4 != 0;
    r.alone_distance_mm = r.alone_success ? 0.8 : 4.0;
    r.alone_steps = 5;
    r.alone_converged = true;
    r.u1_position_mm2 = r.alone_success ? -1.0 - k : 1.0;
    r.u1_rotation_rad = -0.5;
    r.var0_position_mm2 = 2.0 + k;
    r.var0_rotation_rad = 0.1;
    r.system_success = r.alone_success;
    r.system_distance_mm = r.alone_distance_mm;
    r.run_dir = (dir / "trials" / std::to_string(k)).string();
    if (ground_truth) {  // the failures ended 9 mm off on the nodes; one success 4 mm off
      r.alone_node_distance_mm = r.alone_success ? (k == 5 ? 4.0 : 1.0) : 9.0;
      r.requested = !r.alone_success;
      if (r.requested) r.requested_at_step = 1;
      r.surgeon_node_distance_mm = 0.5;
      if (!r.alone_success) r.irreversible_step = 3;  // moved away at step 3, asked at t = 1
    }
    rs.push_back(r);
  }
  tissueguard::run::RunInfo info;
  info.suite = "sample";
  info.suite_file = "sample.yaml";
  info.groups = {"calibration-in", "in-distribution"};
  info.success_chamfer_mm = 1.5;
  info.targets = {{"autonomy", 0.6}};
  const fs::path run = dir / "run";
  tissueguard::run::write_run(rs, info, run.string());
  return run;
}
}  // namespace

TEST_CASE("the results page is written from the run's summary and table, figures beside it") {
  const fs::path dir = fs::temp_directory_path() / ("tg_report_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const fs::path run = write_sample_run(dir);
  const std::string page =
      tissueguard::run::write_report(run.string(), (dir / "docs").string(), "9.9");
  CHECK(page == (dir / "docs" / "RESULTS.md").string());
  const std::string md = text(page);
  CHECK(md.find("- suite: `sample.yaml` (sample), 8 trials") != std::string::npos);
  CHECK(md.find("- tissueguard 9.9\n") != std::string::npos);
  CHECK(md.find("| autonomy, TN / (TN + FP) | 0.789 positional (rotational 0.579, both 0.526) | "
                "≥ 0.60 | ") != std::string::npos);
  CHECK(md.find("## Table I") != std::string::npos);
  CHECK(md.find("| in-distribution | Positional |") != std::string::npos);
  CHECK(md.find(" held-out trials, as the confusion below; on the 4 calibration trials") !=
        std::string::npos);
  CHECK(fs::exists(dir / "docs" / "results" / "summary.json"));
  const json s = json::parse(text(run / "summary.json"));
  for (const auto& f : s["figures"])
    CHECK(fs::exists(dir / "docs" / "results" / f.get<std::string>()));
  fs::remove_all(dir);
}

TEST_CASE("the results page judges detection on the surface nodes where the run has them") {
  const fs::path dir =
      fs::temp_directory_path() / ("tg_report_test_nodes_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  std::string md = text(tissueguard::run::write_report(write_sample_run(dir).string(),
                                                       (dir / "docs").string(), "9.9"));
  CHECK(md.find("## Detection judged on the surface nodes") == std::string::npos);  // none
  fs::remove_all(dir);
  md = text(tissueguard::run::write_report(write_sample_run(dir, true).string(),
                                           (dir / "docs").string(), "9.9"));
  CHECK(md.find("## Detection judged on the surface nodes") != std::string::npos);
  // Held out: trials 4-7; trial 4 failed (gross, handed over at t = 1), 5 is a near miss.
  CHECK(md.find("| gross_failure | 1 | 0 | 1 | 1 | 1 |") != std::string::npos);
  CHECK(md.find("| near_miss | 1 | 1 | 0 | 0 | 0 |") != std::string::npos);
  CHECK(md.find("| clear_success | 2 | 2 | 0 | 0 | 0 |") != std::string::npos);
  CHECK(md.find("System success judged on the nodes (a hand-over counts the surgeon run's): "
                "0.750") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("a renamed or missing key of summary.json is an error naming the file and the key") {
  const fs::path dir =
      fs::temp_directory_path() / ("tg_report_test_keys_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const fs::path run = write_sample_run(dir);
  const std::string summary = (run / "summary.json").string();
  const json good = json::parse(text(summary));
  auto refusal = [&](const json& s) {
    std::ofstream(summary) << s.dump(2);
    try {
      tissueguard::run::write_report(run.string(), (dir / "docs").string(), "9.9");
    } catch (const tissueguard::FormatError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  json renamed = good;
  renamed["confusion"]["autonomy_rate"] = renamed["confusion"]["autonomy"];
  renamed["confusion"].erase("autonomy");
  CHECK(refusal(renamed) == summary + ": confusion.autonomy: missing");
  json missing = good;
  missing["failure_hand_overs"].erase("at_stop");
  CHECK(refusal(missing) == summary + ": failure_hand_overs.at_stop: missing");
  json wrong = good;
  wrong["trials"] = "eight";
  CHECK(refusal(wrong) == summary + ": trials: not an integer");
  json group = good;
  group["alone_success_by_group"][1].erase("torn");
  CHECK(refusal(group) == summary + ": alone_success_by_group[1].torn: missing");
  // Nothing was copied or written for a refused summary.
  CHECK_FALSE(fs::exists(dir / "docs"));
  // Keys the writer leaves out where they do not apply stay optional.
  json plain = good;
  plain.erase("auroc_calibration");
  plain.erase("kl");
  CHECK(refusal(plain) == "");
  // A summary from before the lead time, the levers and the offline estimators still reads.
  json older = good;
  older.erase("lead_time");
  older.erase("levers");
  for (const char* k : {"slope_ls2", "slope_ls3", "slope_u1_normalised", "slope_u2_normalised"}) {
    older["auroc"]["position"].erase(k);
    older["auroc"]["position"].erase(std::string(k) + "_ci95");
  }
  CHECK(refusal(older) == "");
  // One that has them is read strictly.
  json lever = good;
  lever["levers"]["levers"][0]["gross"].erase("auroc_ci95");
  CHECK(refusal(lever) == summary + ": levers.levers[0].gross.auroc_ci95: missing");
  fs::remove_all(dir);
}

TEST_CASE(
    "the results page shows each class's median trial, sets the requests against the "
    "irreversible steps and lists the levers") {
  const fs::path dir =
      fs::temp_directory_path() / ("tg_report_test_lead_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  std::string md = text(tissueguard::run::write_report(write_sample_run(dir).string(),
                                                       (dir / "docs").string(), "9.9"));
  CHECK(md.find("## Lead time") == std::string::npos);  // no ground truth
  CHECK(md.find("## Early scores against both labels") != std::string::npos);
  CHECK(md.find("| AUROC of offline slope estimators") != std::string::npos);
  fs::remove_all(dir);
  const fs::path run = write_sample_run(dir, true);
  // The held-out clear successes are trials 6 and 7 (1 mm each): the first is the median one.
  fs::create_directories(dir / "trials" / "6" / "alone");
  std::ofstream(dir / "trials" / "6" / "alone" / "final.png") << "png";
  md = text(tissueguard::run::write_report(run.string(), (dir / "docs").string(), "9.9"));
  CHECK(md.find("![clear_success](results/severity_clear_success.png)\n\n*clear_success: "
                "in-distribution 6, surface nodes 1.00 mm off, camera Chamfer 0.80 mm*") !=
        std::string::npos);
  CHECK(text(dir / "docs" / "results" / "severity_clear_success.png") == "png");
  CHECK(md.find("*gross_failure: in-distribution 4, surface nodes 9.00 mm off, camera Chamfer "
                "4.00 mm (no picture: ") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "docs" / "results" / "severity_gross_failure.png"));
  // Held out: one gross failure (trial 4), irreversible at 3, handed over at 1.
  CHECK(md.find("| 1 | 1 | 1 | 0 | 0 | 0 | 0 (0) |") != std::string::npos);
  CHECK(md.find("| in-distribution 4 | 3 | 1 | 2 |") != std::string::npos);
  // The held-out u_p(1) ranks the one failure first (1.0 against -6 .. -8): AUROC 1 on both
  // labels; with one failure there is no interval, so no verdict against the trivial scores.
  CHECK(md.find("| u_p(1), the paper's slope [mm²/step] | 1 | 1.000 (1 of 4) | no: ") !=
        std::string::npos);
  CHECK(md.find("| random (every trial the same score) | 0 | 0.500 (1 of 4) | trivial |") !=
        std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE(
    "the page sets each of the paper's claims beside the measured figure with its verdict, and "
    "shows the floor of a noise run named with --noise") {
  const fs::path dir =
      fs::temp_directory_path() / ("tg_report_claims_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const fs::path run = write_sample_run(dir);
  std::string md =
      text(tissueguard::run::write_report(run.string(), (dir / "docs").string(), "9.9"));
  // In distribution 3 of 4 finish: the paper's 100 % lies above the interval.
  CHECK(md.find("## What reproduces and what does not") != std::string::npos);
  CHECK(md.find("| in distribution the policy alone reaches the goal | 100 % | 0.750 [") !=
        std::string::npos);
  CHECK(md.find("(3 of 4) | – | does not reproduce (ours lower) |") != std::string::npos);
  CHECK(md.find("The detector's noise floor") == std::string::npos);  // none in this run
  // On the nodes' label the detection study's goals, each judged on its side of the goal: the
  // gross failure asked at t = 1, no clear success asked, the near miss left to the robot.
  md = text(tissueguard::run::write_report(write_sample_run(dir, true).string(),
                                           (dir / "docs").string(), "9.9"));
  CHECK(md.find("| gross failures handed over by step 2 ≥ 0.80 | 1.000 [") != std::string::npos);
  CHECK(md.find("| clear successes handed over by step 2 ≤ 0.15 | 0.000 [") != std::string::npos);
  CHECK(md.find("| system success judged on the nodes ≥ 0.95 | 0.750 [") != std::string::npos);
  CHECK(md.find("] | **no** |") != std::string::npos);
  // A noise run: two worlds drawn twice each, one of them failing.
  std::vector<TrialResult> rs;
  for (int w = 0; w < 2; ++w)
    for (int d = 0; d < 2; ++d) {
      TrialResult r;
      r.group = "noise";
      r.kind = d == 0 ? "ensemble" : "repeat";
      r.scenario = "s.yaml";
      r.seed = w;
      r.alone_success = w == 0;
      r.alone_distance_mm = w == 0 ? 0.8 : 4.0;
      r.alone_steps = 5;
      r.u1_position_mm2 = d == 0 ? 1.0 : -1.0;
      r.u1_rotation_rad = -0.5;
      r.var0_position_mm2 = w == 0 ? 2.0 + d : 40.0 + d;
      r.var0_rotation_rad = 0.1;
      r.system_success = r.alone_success;
      r.system_distance_mm = r.alone_distance_mm;
      r.run_dir = (dir / "noise-trials" / std::to_string(w * 2 + d)).string();
      rs.push_back(r);
    }
  tissueguard::run::RunInfo info;
  info.suite = "noise";
  info.suite_file = "noise.yaml";
  info.groups = {"noise"};
  info.success_chamfer_mm = 1.5;
  const fs::path noise = dir / "noise";
  tissueguard::run::write_run(rs, info, noise.string());
  md = text(
      tissueguard::run::write_report(run.string(), (dir / "docs").string(), "9.9", noise.string()));
  CHECK(md.find("## The detector's noise floor\n\nFrom the noise run `" + noise.string()) !=
        std::string::npos);
  CHECK(md.find(" --noise " + noise.string() + "` from the run's") != std::string::npos);
  CHECK(md.find("| var0_position_mm2 | ") != std::string::npos);
  CHECK(md.find("SNR under camera and sampling noise: u(1) ") != std::string::npos);
  CHECK(fs::exists(dir / "docs" / "results" / "noise_summary.json"));
  // A run without noise draws named as the noise run is refused, naming its file.
  CHECK_THROWS_WITH_AS(
      tissueguard::run::write_report(run.string(), (dir / "docs").string(), "9.9", run.string()),
      doctest::Contains("detector_noise"), tissueguard::FormatError);
  fs::remove_all(dir);
}
