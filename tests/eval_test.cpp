// The evaluation harness end to end on a tiny suite: every output is produced and
// well-formed, and calibrate reads it back. Random-weight ensemble: outputs, not numbers.
#include <doctest/doctest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "binary_support.h"
#include "random_ensemble_config.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/episode_schema.h"
#include "tissueguard/run/evaluation.h"
#include "tissueguard/run/report.h"
#include "tissueguard/run/scoring.h"
#include "tissueguard/run/suite.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
const std::string kRoot = "/tmp/tg_eval_test";

int sh(const std::string& cmd, std::string* out = nullptr) {
  const auto r = tg_test_support::run_shell(cmd + " 2>&1");
  if (out) *out = r.output;
  return r.status;
}
}  // namespace

TEST_CASE("a small suite writes trials, summary, Table I and figures, and calibrate reads them") {
  fs::remove_all(kRoot);
  fs::create_directories(kRoot);
  const std::string config = tg_test_support::random_ensemble_config(
      kRoot, 3, 11,
      {{"max_steps: 20", "max_steps: 3"}, {"termination_mm: 1.0", "termination_mm: 0.0"}});
  const std::string src = TG_SOURCE_DIR;
  std::ofstream(kRoot + "/suite.yaml")
      << "name: tiny\nconfig: " << config
      << "\nworkers: 2\nsystem_runs: all\nmc_dropout_rates: [0.5]\n"
      << "mc_groups: [in-distribution]\n"
      << "servo: {limits: {max_translation_m: 0.008}}\n"  // a lever over the config's 10 mm
      << "targets: {system_success: 0.95, autonomy: 0.6, auroc_u1: 0.8, alone_group: "
         "in-distribution, "
         "alone_success: 0.85}\ngroups:\n"
      << "  - {name: calibration-in, scenario: " << src
      << "/config/scenarios/default.yaml, trials: 2, first_seed: 11, calibration: true}\n"
      << "  - {name: in-distribution, scenario: " << src
      << "/config/scenarios/default.yaml, trials: 1, first_seed: 21}\n"
      << "  - {name: ood-grasp, scenario: " << src
      << "/config/scenarios/suboptimal_grasp.yaml, trials: 1, first_seed: 31}\n";
  const std::string bin = std::getenv("TG_BIN");
  std::string out;
  const int rc = sh(bin + " eval --suite " + kRoot + "/suite.yaml --out " + kRoot + "/run", &out);
  INFO(out);
  REQUIRE(rc == 0);
  const json s = json::parse(std::ifstream(kRoot + "/run/summary.json"));
  CHECK(s["trials"] == 4);
  CHECK(s["episodes"].size() == 5);  // the four trials and the MC-dropout run, each with its kind
  for (const auto& e : s["episodes"]) {
    CHECK(e.contains("scenario"));
    CHECK(e.contains("success"));
    CHECK(e.contains("requested_at_step"));
    CHECK(e.contains("final_distance_mm"));
  }
  for (const char* f : {"accuracy", "fpr", "fnr", "system_success", "autonomy", "baseline_success"})
    CHECK(s["confusion"].contains(f));
  // Each rate of the held-out trials carries its 95 % interval, and it holds the rate.
  const double sys = s["confusion"]["system_success"].get<double>();
  REQUIRE(s["confusion"]["system_success_ci95"].is_array());
  CHECK(s["confusion"]["system_success_ci95"][0].get<double>() <= sys);
  CHECK(s["confusion"]["system_success_ci95"][1].get<double>() >= sys);
  for (const auto& g : s["alone_success_by_group"]) CHECK(g["alone_success_ci95"].is_array());
  CHECK(s["tables"].contains("in-distribution"));
  // Per group in suite order, the MC-dropout comparison after the suite's own groups.
  std::vector<std::string> order;
  for (const auto& g : s["alone_success_by_group"]) order.push_back(g["group"]);
  CHECK(order == std::vector<std::string>{"calibration-in", "in-distribution", "ood-grasp",
                                          "in-distribution (MC dropout 50%)"});
  for (const auto& e : s["episodes"]) {
    CHECK(e["alone_node_distance_mm"].is_number());
    CHECK(e["final_node_distance_mm"].is_number());
  }
  CHECK(s["floor"]["camera_noise_mm"]["n"].get<int>() > 0);
  // The suite's servo setting is what every trial ran with, and the run says so.
  CHECK(s["loop"]["max_translation_m"].get<double>() == doctest::Approx(0.008));
  CHECK(s["loop"]["max_steps"] == 3);  // the config's, untouched
  for (const char* run :
       {"calibration-in_11/alone", "ood-grasp_31/system", "in-distribution_21/alone"}) {
    std::ifstream rec(kRoot + "/run/trials/" + run + "/episode.jsonl");
    std::string first;
    REQUIRE(std::getline(rec, first));
    INFO(run);
    CHECK(json::parse(first)["limits"]["max_translation_m"].get<double>() ==
          doctest::Approx(0.008));
  }
  // The paper's comparison on the same worlds: the ensemble's trials of the MC-dropout
  // groups beside each rate's runs of them.
  const json& by_policy = s["detection_by_policy"];
  REQUIRE(by_policy.size() == 2);
  CHECK(by_policy[0]["policy"] == "ensemble");
  CHECK(by_policy[0]["rate"].is_null());
  CHECK(by_policy[1]["policy"] == "mc_dropout");
  CHECK(by_policy[1]["rate"] == doctest::Approx(0.5));
  CHECK(by_policy[0]["trials"] == by_policy[1]["trials"]);
  CHECK(by_policy[1]["auroc"]["position"].contains("slope_u1"));
  // The held-out failures' hand-overs add up to the failures.
  const json& h = s["failure_hand_overs"];
  CHECK(h["at_first_step"].get<int>() + h["at_stop"].get<int>() + h["at_step_limit"].get<int>() +
            h["missed"].get<int>() ==
        h["failures"].get<int>());
  CHECK(h["failures"].get<int>() ==
        s["confusion"]["tp"].get<int>() + s["confusion"]["fn"].get<int>());
  std::ifstream table(kRoot + "/run/table.md");
  std::string md((std::istreambuf_iterator<char>(table)), {});
  CHECK(md.find("| in-distribution | Positional |") != std::string::npos);
  CHECK(fs::exists(kRoot + "/run/roc_position.png"));
  CHECK(fs::exists(kRoot + "/run/threshold_sweep_position.png"));
  const int crc =
      sh(bin + " calibrate --trials " + kRoot + "/run --out " + kRoot + "/th.yaml --p-fail-fp 0.5",
         &out);
  INFO(out);
  CHECK(crc == 0);
  std::ifstream th(kRoot + "/th.yaml");
  std::string y((std::istreambuf_iterator<char>(th)), {});
  CHECK(y.find("position_threshold_mm2:") != std::string::npos);
  CHECK(y.find("progress_check: false") != std::string::npos);
  // A full disk under the thresholds file fails naming it; the trials are never an output.
  std::string full;
  CHECK(sh(bin + " calibrate --trials " + kRoot + "/run --out /dev/full", &full) == 1);
  CHECK(full.find("/dev/full") != std::string::npos);
  CHECK(sh(bin + " calibrate --trials " + kRoot + "/run --out " + kRoot + "/run/trials.jsonl",
           &full) == 2);
  CHECK(full.find("input") != std::string::npos);
  // The results page is generated from the run, figures copied beside it.
  const int rrc = sh(bin + " eval --report " + kRoot + "/run --docs " + kRoot + "/docs", &out);
  INFO(out);
  CHECK(rrc == 0);
  std::ifstream page(kRoot + "/docs/RESULTS.md");
  std::string results((std::istreambuf_iterator<char>(page)), {});
  CHECK(results.find("## Table I") != std::string::npos);
  CHECK(results.find("| in-distribution | Positional |") != std::string::npos);
  // The suite's targets stand beside the paper's goals and the measured figures.
  CHECK(s["targets"]["system_success"] == 0.95);
  CHECK(results.find("| autonomy, TN / (TN + FP) | 0.789 positional (rotational 0.579, both 0.526) "
                     "| ≥ 0.60 | ") != std::string::npos);  // the paper quoted, the goal apart
  CHECK(results.find("| policy alone, in-distribution | 1.00 (20 of 20) | ≥ 0.85 | ") !=
        std::string::npos);
  CHECK(results.find("| ≥ 0.80 and above raw | ") != std::string::npos);
  CHECK(results.find("failing trials (the policy alone failed) were handed to the surgeon: ") !=
        std::string::npos);
  CHECK(results.find("| MC dropout 50 % | ") != std::string::npos);
  CHECK(results.find("- loop: at most 8 mm and 0.524 rad a step, gain 1, 1 input draw(s), at "
                     "most 3 steps") != std::string::npos);
  CHECK(fs::exists(kRoot + "/docs/results/summary.json"));
  CHECK(fs::exists(kRoot + "/docs/results/roc_position.png"));
}

namespace {
std::vector<json> trial_lines(const std::string& run) {
  std::vector<json> v;
  std::ifstream in(run + "/trials.jsonl");
  for (std::string l; std::getline(in, l);)
    if (!l.empty()) v.push_back(json::parse(l));
  return v;
}
void write_thresholds(const std::string& path, const std::string& mode, double p, double r) {
  std::ofstream(path) << "meta_policy:\n  mode: " << mode << "\n  position_threshold_mm2: " << p
                      << "\n  rotation_threshold_rad: " << r << "\n";
}
}  // namespace

TEST_CASE(
    "rescore applies other thresholds to a run exactly and refuses a trial without its surgeon "
    "run") {
  // Needs the run of the test above (same process order: doctest runs them in file order).
  REQUIRE(fs::exists(kRoot + "/run/trials.jsonl"));
  const std::string bin = std::getenv("TG_BIN");
  std::string out;
  write_thresholds(kRoot + "/all.yaml", "either", -1e6, -10);
  write_thresholds(kRoot + "/none.yaml", "both", 1e6, 10);
  REQUIRE(sh(bin + " eval --rescore " + kRoot + "/run --thresholds " + kRoot + "/all.yaml --out " +
                 kRoot + "/all",
             &out) == 0);
  REQUIRE(sh(bin + " eval --rescore " + kRoot + "/run --thresholds " + kRoot + "/none.yaml --out " +
                 kRoot + "/none",
             &out) == 0);
  const auto all = trial_lines(kRoot + "/all"), none = trial_lines(kRoot + "/none");
  REQUIRE(all.size() == none.size());
  int main_trials = 0;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i]["group"].get<std::string>().find("MC dropout") != std::string::npos) continue;
    ++main_trials;
    CAPTURE(all[i].dump());
    REQUIRE(all[i]["surgeon_success"].is_boolean());
    CHECK(all[i]["requested"] == true);
    CHECK(all[i]["system_success"] == all[i]["surgeon_success"]);
    CHECK(none[i]["requested"] == false);
    CHECK(none[i]["system_success"] == none[i]["alone_success"]);
  }
  CHECK(main_trials == 4);
  const json s = json::parse(std::ifstream(kRoot + "/all/summary.json"));
  CHECK(s["rescored_from"] == kRoot + "/run");
  CHECK(s["meta_policy"]["position_threshold_mm2"] == doctest::Approx(-1e6));
  CHECK(s["confusion"]["fn"] == 0);
  CHECK(s["detection_by_policy"].size() == 2);  // the MC runs' rate and group read back
  CHECK(fs::exists(kRoot + "/all/table.md"));

  // A run whose trials lack the surgeon run cannot be rescored to request them.
  fs::create_directories(kRoot + "/stripped");
  fs::copy_file(kRoot + "/run/summary.json", kRoot + "/stripped/summary.json",
                fs::copy_options::overwrite_existing);
  {
    std::ofstream o(kRoot + "/stripped/trials.jsonl");
    for (auto t : trial_lines(kRoot + "/run")) {
      t["surgeon_success"] = nullptr;
      o << t.dump() << "\n";
    }
  }
  const int rc = sh(bin + " eval --rescore " + kRoot + "/stripped --thresholds " + kRoot +
                        "/all.yaml --out " + kRoot + "/x",
                    &out);
  CHECK(rc == 2);
  CHECK(out.find("system_runs: all") != std::string::npos);
}

TEST_CASE("the AUROCs are of the held-out trials, and the calibration trials' are reported apart") {
  // Needs the run of the first test. Scores are set so that u_p(1) ranks the calibration
  // failure first and the held-out failure last: mixed, the two would cancel to 0.5.
  REQUIRE(fs::exists(kRoot + "/run/trials.jsonl"));
  const std::string bin = std::getenv("TG_BIN");
  const std::string run = kRoot + "/ranked";
  fs::remove_all(run);
  fs::create_directories(run);
  fs::copy_file(kRoot + "/run/summary.json", run + "/summary.json");
  int cal = 0, held = 0;
  {
    std::ofstream o(run + "/trials.jsonl");
    for (auto t : trial_lines(kRoot + "/run")) {
      if (t["kind"] == "ensemble") {
        const bool is_cal = t["calibration"].get<bool>();
        const bool fails = (is_cal ? cal++ : held++) == 0;
        t["alone_success"] = !fails;
        t["u1_position_mm2"] = (fails == is_cal) ? 1.0 : -1.0;
      }
      o << t.dump() << "\n";
    }
  }
  REQUIRE(cal == 2);
  REQUIRE(held == 2);
  std::string out;
  REQUIRE(sh(bin + " eval --rescore " + run + " --thresholds " + kRoot + "/none.yaml --out " + run +
                 "-x",
             &out) == 0);
  const json s = json::parse(std::ifstream(run + "-x/summary.json"));
  CHECK(s["auroc"]["trials"] == 2);
  CHECK(s["auroc"]["position"]["slope_u1"] == doctest::Approx(0.0));
  CHECK(s["auroc_calibration"]["trials"] == 2);
  CHECK(s["auroc_calibration"]["position"]["slope_u1"] == doctest::Approx(1.0));
  CHECK(s["confusion"]["tn"].get<int>() + s["confusion"]["fn"].get<int>() == 2);
}

TEST_CASE(
    "calibrate --progress fits the least first-step ratio between the failures and the rest") {
  // Needs the run of the first test: its trials with first-step progress set so that the
  // failures barely followed their prediction (0.1) and the successes did (0.9).
  REQUIRE(fs::exists(kRoot + "/run/trials.jsonl"));
  const std::string bin = std::getenv("TG_BIN");
  const std::string run = kRoot + "/progress";
  fs::remove_all(run);
  fs::remove_all(run + "-x");
  fs::create_directories(run);
  fs::copy_file(kRoot + "/run/summary.json", run + "/summary.json");
  int n = 0;
  {
    std::ofstream o(run + "/trials.jsonl");
    for (auto t : trial_lines(kRoot + "/run")) {
      if (t["kind"] == "ensemble") {
        const bool fails = n++ % 4 == 0;  // one in four: requesting none beats all
        t["alone_success"] = !fails;
        t["progress1"] = fails ? 0.1 : 0.9;
        // u(1) ranks the failures below the successes: its best threshold requests none.
        t["u1_position_mm2"] = fails ? -200.0 : -100.0;
        t["u1_rotation_rad"] = fails ? -20.0 : -10.0;
      }
      o << t.dump() << "\n";
    }
  }
  REQUIRE(n >= 4);
  std::string out;
  REQUIRE(
      sh(bin + " calibrate --trials " + run + " --all-trials --out " + run + "/th.yaml --progress",
         &out) == 0);
  std::ifstream th(run + "/th.yaml");
  const std::string y((std::istreambuf_iterator<char>(th)), {});
  CHECK(y.find("progress_check: true") != std::string::npos);
  CHECK(out.find("\"progress\"") != std::string::npos);
  tissueguard::MetaPolicyConfig loaded;
  tissueguard::config::apply_thresholds_file(run + "/th.yaml", loaded);
  CHECK(loaded.progress_check);
  CHECK(loaded.progress_min_ratio > 0.1);   // requests every failure ...
  CHECK(loaded.progress_min_ratio <= 0.9);  // ... and no success
  // The score's AUROC is reported beside the others: here it ranks perfectly.
  REQUIRE(sh(bin + " eval --rescore " + run + " --thresholds " + kRoot + "/none.yaml --out " + run +
                 "-x",
             &out) == 0);
  const json s = json::parse(std::ifstream(run + "-x/summary.json"));
  CHECK(s["auroc_calibration"]["position"]["progress1"] == doctest::Approx(1.0));
  // Without a single first-step progress (null: not measured) there is nothing to fit: a
  // clear error.
  {
    std::ofstream o(run + "/trials.jsonl");
    for (auto t : trial_lines(kRoot + "/run")) {
      t["progress1"] = nullptr;
      o << t.dump() << "\n";
    }
  }
  CHECK(
      sh(bin + " calibrate --trials " + run + " --all-trials --out " + run + "/th2.yaml --progress",
         &out) == 2);
  CHECK(out.find("no trial left to the progress check") != std::string::npos);
}

TEST_CASE("calibrate --view fits the view check's least ratio, judged on the nodes with --label") {
  // Needs the run of the first test. Here the camera passes every trial, but one in four
  // ended with its nodes 8 mm off (a sheet that slid in its own plane): on the nodes those
  // needed the surgeon, and their views closed little of their distance as the tool moved.
  REQUIRE(fs::exists(kRoot + "/run/trials.jsonl"));
  const std::string bin = std::getenv("TG_BIN");
  const std::string run = kRoot + "/view";
  fs::remove_all(run);
  fs::create_directories(run);
  fs::copy_file(kRoot + "/run/summary.json", run + "/summary.json");
  int n = 0;
  auto write = [&](bool ground_truth) {
    n = 0;
    std::ofstream o(run + "/trials.jsonl");
    for (auto t : trial_lines(kRoot + "/run")) {
      if (t["kind"] == "ensemble") {
        const bool slid = n++ % 4 == 0;
        t["alone_success"] = true;
        t["alone_torn"] = false;
        t["alone_step_limited"] = false;
        t["alone_node_distance_mm"] = ground_truth ? json(slid ? 8.0 : 1.0) : json(nullptr);
        t["view_distance0_mm"] = 12.0;
        t["view_progress1"] = slid ? 0.2 : 0.9;
        t["view_progress2"] = slid ? 0.1 : 1.0;
        t["u1_position_mm2"] = -100.0;  // the slope check requests none
        t["u1_rotation_rad"] = -10.0;
      }
      o << t.dump() << "\n";
    }
  };
  write(true);
  REQUIRE(n >= 4);
  std::string out;
  REQUIRE(sh(bin + " calibrate --trials " + run + " --all-trials --out " + run +
                 "/th.yaml --view --label nodes",
             &out) == 0);
  tissueguard::MetaPolicyConfig loaded;
  tissueguard::config::apply_thresholds_file(run + "/th.yaml", loaded);
  CHECK(loaded.view_check);
  CHECK(loaded.view_min_ratio > 0.1);   // requests every slid sheet (its least ratio) ...
  CHECK(loaded.view_min_ratio <= 0.9);  // ... and no clear success
  CHECK(out.find("\"label\": \"nodes\"") != std::string::npos);
  // On the camera's label nothing needed the surgeon: the check would only cost autonomy.
  REQUIRE(sh(bin + " calibrate --trials " + run + " --all-trials --out " + run +
                 "/th-camera.yaml --view",
             &out) == 0);
  tissueguard::MetaPolicyConfig camera;
  tissueguard::config::apply_thresholds_file(run + "/th-camera.yaml", camera);
  CHECK(camera.view_min_ratio <= 0.1);
  // Without the slope check (u(1) here ranks nothing on the nodes' label) the view check is
  // fitted on every trial, and the file says the slope check is off.
  REQUIRE(sh(bin + " calibrate --trials " + run + " --all-trials --out " + run +
                 "/th-none.yaml --view --label nodes --steps none",
             &out) == 0);
  tissueguard::MetaPolicyConfig none;
  tissueguard::config::apply_thresholds_file(run + "/th-none.yaml", none);
  CHECK(none.steps == tissueguard::CheckSteps::kNone);
  CHECK(none.view_check);
  CHECK(none.view_min_ratio > 0.1);
  CHECK(none.view_min_ratio <= 0.9);
  CHECK(out.find("\"threshold\": null") != std::string::npos);
  // With no check left to fit there is nothing to write.
  CHECK(sh(bin + " calibrate --trials " + run + " --all-trials --out " + run +
               "/th-empty.yaml --steps none",
           &out) == 2);
  CHECK(out.find("no check to fit") != std::string::npos);
  // Trials without ground truth cannot be judged on the nodes: a clear error.
  write(false);
  CHECK(sh(bin + " calibrate --trials " + run + " --all-trials --out " + run +
               "/th-bad.yaml --view --label nodes",
           &out) == 2);
  CHECK(out.find("has no ground truth") != std::string::npos);
  CHECK(sh(bin + " calibrate --trials " + run + " --out " + run + "/th-x.yaml --label eyes",
           &out) == 2);
}

TEST_CASE("the failures' hand-overs are counted by when they came: t = 1, the stop, the limit") {
  using tissueguard::run::TrialResult;
  auto trial = [](bool success, std::optional<int> step, bool step_limited) {
    TrialResult r;
    r.alone_success = success;
    r.requested = step.has_value();
    r.requested_at_step = step;
    r.alone_step_limited = step_limited;
    r.alone_converged = !step_limited;
    r.alone_steps = step && *step > 1 ? *step : 20;  // where the run ended
    return r;
  };
  const std::vector<TrialResult> rs = {trial(false, 1, false),
                                       trial(false, 1, true),   // u(1) at t = 1, either way
                                       trial(false, 7, false),  // the completion check
                                       trial(false, 20, true),
                                       trial(false, 20, true),             // out of steps
                                       trial(false, std::nullopt, false),  // missed
                                       trial(true, 5, false),
                                       trial(true, std::nullopt, false)};  // successes: not counted
  const auto h = tissueguard::run::failure_hand_overs_json(rs);
  CHECK(h["failures"] == 6);
  CHECK(h["at_first_step"] == 2);
  CHECK(h["at_stop"] == 1);
  CHECK(h["at_step_limit"] == 2);
  CHECK(h["missed"] == 1);
  CHECK(h["median_request_step"].get<double>() == doctest::Approx(7.0));  // of 1, 1, 7, 20, 20
  CHECK(tissueguard::run::failure_hand_overs_json({})["median_request_step"].is_null());
}

TEST_CASE(
    "a trial is requested at t = 1 on its slope, else where it stopped when the completion check "
    "fails") {
  using tissueguard::MetaPolicyConfig;
  MetaPolicyConfig meta;  // u_p(1) above -0.31 mm^2 requests (position mode)
  tissueguard::run::TrialResult r;
  r.u1_position_mm2 = -5.0;
  r.u1_rotation_rad = -5.0;
  r.alone_converged = true;
  r.alone_steps = 7;
  r.var_final_position_mm2 = 3.0;
  CHECK_FALSE(tissueguard::run::request_step(r, meta).has_value());  // the check is off
  meta.completion_check = true;
  meta.completion_threshold_mm2 = 2.0;
  CHECK(tissueguard::run::request_step(r, meta) == 7);
  r.var_final_position_mm2 = 1.0;
  CHECK_FALSE(tissueguard::run::request_step(r, meta).has_value());
  r.var_final_position_mm2 = 3.0;
  r.alone_converged = false;  // ended otherwise (a fault): no stop to check
  CHECK_FALSE(tissueguard::run::request_step(r, meta).has_value());
  r.alone_step_limited = true;  // out of steps: handed over there, whatever the spread
  r.var_final_position_mm2 = 0.1;
  CHECK(tissueguard::run::request_step(r, meta) == 7);
  meta.completion_check = false;
  CHECK_FALSE(tissueguard::run::request_step(r, meta).has_value());
  // The progress check requests at t = 1, before any stop.
  r.progress1 = 0.1;
  meta.progress_check = true;
  meta.progress_min_ratio = 0.5;
  CHECK(tissueguard::run::request_step(r, meta) == 1);
  r.progress1 = 0.9;
  CHECK_FALSE(tissueguard::run::request_step(r, meta).has_value());
  r.progress1.reset();  // not measured: nothing to judge
  CHECK_FALSE(tissueguard::run::request_step(r, meta).has_value());
  meta.completion_check = true;
  r.alone_step_limited = false;
  r.var_final_position_mm2 = 3.0;
  r.alone_converged = true;
  r.u1_position_mm2 = 1.0;  // the slope check comes first
  CHECK(tissueguard::run::request_step(r, meta) == 1);
  r.u1_position_mm2.reset();  // stopped at t = 0: no slope, the completion check still looks
  r.u1_rotation_rad.reset();
  r.alone_steps = 0;
  CHECK(tissueguard::run::request_step(r, meta) == 0);
}

TEST_CASE("the view check requests at the first of t = 1, 2 whose view progress is short") {
  using tissueguard::MetaPolicyConfig;
  MetaPolicyConfig meta;
  meta.position_threshold_mm2 = 1e6;  // the slope check never requests here
  meta.rotation_threshold_rad = 10;
  tissueguard::run::TrialResult r;
  r.u1_position_mm2 = -5.0;
  r.u1_rotation_rad = -5.0;
  r.alone_converged = true;
  r.alone_steps = 7;
  r.view_distance0_mm = 10.0;
  r.view_progress1 = 0.9;
  r.view_progress2 = 0.2;
  CHECK_FALSE(tissueguard::run::request_step(r, meta).has_value());  // the check is off
  meta.view_check = true;
  meta.view_min_ratio = 0.5;
  CHECK(tissueguard::run::request_step(r, meta) == 2);
  r.view_progress1 = 0.3;
  CHECK(tissueguard::run::request_step(r, meta) == 1);
  r.view_distance0_mm = 2.0;  // near the goal at t = 0: not judged
  CHECK_FALSE(tissueguard::run::request_step(r, meta).has_value());
  r.view_distance0_mm = 10.0;
  meta.view_last_step = 1;  // judged at t = 1 only
  r.view_progress1 = 0.9;
  CHECK_FALSE(tissueguard::run::request_step(r, meta).has_value());
  r.view_progress1.reset();  // older runs: nothing recorded, nothing judged
  r.view_progress2.reset();
  meta.view_last_step = 2;
  CHECK_FALSE(tissueguard::run::request_step(r, meta).has_value());
}

TEST_CASE("severity counts each class's hand-overs by step 1 and 2, and the deadline curve") {
  using tissueguard::run::TrialResult;
  auto trial = [](double nodes, bool camera_ok, std::optional<int> request, int steps) {
    TrialResult r;
    r.alone_node_distance_mm = nodes;
    r.alone_success = camera_ok;
    r.alone_steps = steps;
    r.requested = request.has_value();
    r.requested_at_step = request;
    r.surgeon_node_distance_mm = 0.2;  // the simulated surgeon finishes on the nodes
    return r;
  };
  std::vector<TrialResult> rs = {
      trial(1.0, true, std::nullopt, 5),  // clear success, left alone
      trial(1.2, true, 1, 6),             // clear success handed over at t = 1: autonomy lost
      trial(4.0, true, std::nullopt, 7),  // near miss the camera passes, not caught
      trial(20.0, false, 2, 20),          // gross failure caught at t = 2
      trial(30.0, false, 9, 20),          // gross failure caught late
  };
  TrialResult robot;  // no ground truth: left out of the severity figures
  robot.alone_success = true;
  rs.push_back(robot);
  const json s = tissueguard::run::severity_json(rs);
  CHECK(s["trials"] == 5);
  CHECK(s["without_ground_truth"] == 1);
  CHECK(s["classes"]["gross_failure"]["trials"] == 2);
  CHECK(s["classes"]["gross_failure"]["handed_over_by_step_1"] == 0);
  CHECK(s["classes"]["gross_failure"]["handed_over_by_step_2"] == 1);
  CHECK(s["classes"]["gross_failure"]["handed_over"] == 2);
  CHECK(s["classes"]["clear_success"]["handed_over_by_step_1"] == 1);
  CHECK(s["classes"]["near_miss"]["camera_success"] == 1);
  // On the nodes: both clear successes, both gross failures (the surgeon's), not the near miss.
  CHECK(s["node_system_success"].get<double>() == doctest::Approx(0.8));
  CHECK(s["autonomy"].get<double>() == doctest::Approx(0.5));  // of the two clear successes
  const json& d = s["deadline"];
  REQUIRE(d.size() == 20);  // up to the most steps a trial took
  CHECK(d[0]["node_system_success"].get<double>() == doctest::Approx(0.4));  // by step 1
  CHECK(d[1]["node_system_success"].get<double>() == doctest::Approx(0.6));  // + the t = 2 catch
  CHECK(d[8]["node_system_success"].get<double>() == doctest::Approx(0.8));  // + the late one
  CHECK(tissueguard::run::severity_json({robot}).is_null());
}

TEST_CASE("an oracle trial succeeds, and with large action noise it fails") {
  const std::string root = kRoot + "_oracle";
  fs::remove_all(root);
  fs::create_directories(root);
  const std::string src = TG_SOURCE_DIR;
  std::ofstream(root + "/suite.yaml")
      << "name: oracle\nworkers: 2\npolicy: oracle\ngroups:\n"
      << "  - {name: exact, scenario: " << src
      << "/config/scenarios/default.yaml, trials: 2, first_seed: 2001}\n"
      << "  - {name: noisy, scenario: " << src
      << "/config/scenarios/default.yaml, trials: 1, first_seed: 2001,"
      << " oracle_noise: {translation_mm: 12, rotation_deg: 10}}\n"
      << "  - {name: still, scenario: " << src
      << "/config/scenarios/default.yaml, trials: 1, first_seed: 2001,"
      << " oracle_noise: {translation_only: true, rotation_deg: 10}}\n";
  const std::string bin = std::getenv("TG_BIN");
  std::string out;
  const int rc = sh(bin + " eval --suite " + root + "/suite.yaml --out " + root + "/run", &out);
  INFO(out);
  REQUIRE(rc == 0);
  const json s = json::parse(std::ifstream(root + "/run/summary.json"));
  REQUIRE(s["alone_success_by_group"].size() == 3);
  const json& exact = s["alone_success_by_group"][0];
  const json& noisy = s["alone_success_by_group"][1];
  // Translation only: every predicted rotation is the identity (rotation noise included).
  CHECK(s["group_info"]["still"]["oracle_noise"]["translation_only"] == true);
  int steps = 0;
  std::ifstream rec(root + "/run/trials/still_2001/alone/episode.jsonl");
  for (std::string line; std::getline(rec, line);) {
    const json r = json::parse(line);
    if (r.value("kind", "") != "step") continue;
    ++steps;
    for (const auto& m : r["members"])
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          CHECK(m["R"][i][j].get<double>() == doctest::Approx(i == j ? 1.0 : 0.0));
  }
  CHECK(steps > 0);
  CHECK(exact["kind"] == "oracle");
  CHECK(exact["alone_success_rate"].get<double>() == 1.0);
  CHECK(exact["final_node_distance_mm"]["max"].get<double>() < 1.0);
  CHECK(noisy["alone_success_rate"].get<double>() == 0.0);
  // Oracle trials are the world's bound, not part of the detection study.
  CHECK(s["trials"] == 0);
}

TEST_CASE("a suite whose trials cannot start fails at the first, not once per trial") {
  const std::string root = kRoot + "_bad";
  fs::remove_all(root);
  fs::create_directories(root);
  // Steps longer than the simulated arm takes: every trial would be refused at its start.
  const std::string config = tg_test_support::random_ensemble_config(
      root, 2, 7, {{"max_translation_m: 0.010", "max_translation_m: 0.040"}});
  const std::string src = TG_SOURCE_DIR;
  std::ofstream(root + "/suite.yaml")
      << "name: bad\nconfig: " << config << "\nworkers: 1\ngroups:\n"
      << "  - {name: a, scenario: " << src
      << "/config/scenarios/default.yaml, trials: 4, first_seed: 1}\n";
  const std::string bin = std::getenv("TG_BIN");
  std::string out;
  const int rc = sh(bin + " eval --suite " + root + "/suite.yaml --out " + root + "/run", &out);
  INFO(out);
  CHECK(rc != 0);
  std::size_t n = 0;
  for (std::size_t at = out.find(" ERROR: "); at != std::string::npos;
       at = out.find(" ERROR: ", at + 1))
    ++n;
  CHECK(n == 1);  // the first trial's error; the other three were never started
  CHECK(out.find("exceeds the simulated arm's servo step limit") != std::string::npos);
}

TEST_CASE(
    "a meta-policy that checks every step requests at the first violating u(t), before the stop") {
  tissueguard::run::TrialResult r;
  r.alone_steps = 6;
  r.alone_converged = true;
  r.var_final_position_mm2 = 3.0;
  r.u1_position_mm2 = -5.0;
  r.u1_rotation_rad = -0.1;
  r.slopes_position_mm2 = {-5.0, -1.0, 40.0, -2.0, -1.0};  // u(1) .. u(5)
  r.slopes_rotation_rad = {-0.1, -0.1, -0.1, -0.1, -0.1};
  tissueguard::MetaPolicyConfig meta;
  meta.position_threshold_mm2 = 18.0;
  meta.completion_check = true;
  meta.completion_threshold_mm2 = 2.0;
  CHECK(tissueguard::run::request_step(r, meta) == 6);  // t = 1 only: the stop's spread
  meta.steps = tissueguard::CheckSteps::kEvery;
  CHECK(tissueguard::run::request_step(r, meta) == 3);  // the spread's jump at t = 3
  meta.steps = tissueguard::CheckSteps::kList;
  meta.step_list = {1, 4};
  CHECK(tissueguard::run::request_step(r, meta) == 6);  // t = 3 is not checked
  meta.step_list = {3};
  CHECK(tissueguard::run::request_step(r, meta) == 3);
  // A request at a later step is not one at the stop: its surgeon run is the one handed
  // over there, which a run handed over at t = 1 is not.
  meta.steps = tissueguard::CheckSteps::kEvery;
  r.requested_at_step = tissueguard::run::request_step(r, meta);
  r.requested = true;
  std::vector<tissueguard::run::TrialResult> one = {r};
  const json h = tissueguard::run::failure_hand_overs_json(one);
  CHECK(h["at_later_step"] == 1);
  CHECK(h["at_stop"] == 0);
}

TEST_CASE("a run with later-step checks records u(t), and its surgeon takes over where eval says") {
  const std::string root = kRoot + "_steps";
  fs::remove_all(root);
  fs::create_directories(root);
  // Random members: u(t) over the steps is whatever they give; a threshold of 0 on every
  // step requests at the first rise after t = 1 or not at all, and either way the live
  // system run must agree with eval's reading of the alone run (eval checks it).
  const std::string config = tg_test_support::random_ensemble_config(
      root, 3, 11,
      {{"steps: first", "steps: every"},
       {"position_threshold_mm2: -0.310", "position_threshold_mm2: 0.0"},
       {"max_steps: 20", "max_steps: 6"},
       {"termination_mm: 1.0", "termination_mm: 0.0"}});
  const std::string src = TG_SOURCE_DIR;
  std::ofstream(root + "/suite.yaml")
      << "name: steps\nconfig: " << config
      << "\nworkers: 2\nsystem_runs: all\ngroups:\n  - {name: a, scenario: " << src
      << "/config/scenarios/default.yaml, trials: 4, first_seed: 1}\n";
  std::string out;
  const int rc = sh(std::string(std::getenv("TG_BIN")) + " eval --suite " + root +
                        "/suite.yaml --out " + root + "/run",
                    &out);
  INFO(out);
  REQUIRE(rc == 0);
  std::ifstream in(root + "/run/trials.jsonl");
  std::string line;
  int n = 0, from_first = 0;
  while (std::getline(in, line)) {
    const json t = json::parse(line);
    ++n;
    if (t["surgeon_handover_step"] == 1) ++from_first;
    CHECK(t["slopes_position_mm2"].size() >= 1);
    CHECK(t["slopes_position_mm2"].size() == t["slopes_rotation_rad"].size());
    CHECK(t["slopes_position_mm2"][0].get<double>() ==
          doctest::Approx(t["u1_position_mm2"].get<double>()));
    if (t["requested"] == true && t["requested_at_step"] != t["alone_steps"])
      CHECK(t["surgeon_handover_step"] == t["requested_at_step"]);
  }
  CHECK(n == 4);
  // The surgeon's floor is of the runs handed over at t = 1 only (a later hand-over starts
  // from a state the policy made).
  const json s = json::parse(std::ifstream(root + "/run/summary.json"));
  CHECK(from_first < n);
  CHECK(s["floor"]["surgeon_mm"]["n"] == from_first);
  // A run recorded without u(t) after t = 1 (empty lists) cannot be rescored for later-step
  // checks.
  const std::string old_run = root + "/old";
  fs::create_directories(old_run);
  fs::copy_file(root + "/run/summary.json", old_run + "/summary.json");
  {
    std::ofstream o(old_run + "/trials.jsonl");
    for (auto t : trial_lines(root + "/run")) {
      t["slopes_position_mm2"] = json::array();
      t["slopes_rotation_rad"] = json::array();
      o << t.dump() << "\n";
    }
  }
  std::ofstream(root + "/th.yaml")
      << "meta_policy:\n  mode: position\n  position_threshold_mm2: 0\n"
         "  rotation_threshold_rad: 10\n  steps: every\n";
  const int old_rc = sh(std::string(std::getenv("TG_BIN")) + " eval --rescore " + old_run +
                            " --thresholds " + root + "/th.yaml --out " + root + "/old-x",
                        &out);
  CHECK(old_rc == 2);
  CHECK(out.find("has no u(t) after t = 1") != std::string::npos);
  // calibrate writes the steps its thresholds are checked at, and needs u(t) for `every`.
  const std::string bin = std::getenv("TG_BIN");
  REQUIRE(sh(bin + " calibrate --trials " + root + "/run --all-trials --steps every --out " + root +
                 "/every.yaml",
             &out) == 0);
  tissueguard::MetaPolicyConfig loaded;
  tissueguard::config::apply_thresholds_file(root + "/every.yaml", loaded);
  CHECK(loaded.steps == tissueguard::CheckSteps::kEvery);
  CHECK(sh(bin + " calibrate --trials " + old_run + " --all-trials --steps every --out " + root +
               "/every-old.yaml",
           &out) == 2);
  CHECK(out.find("has no u(t) after t = 1") != std::string::npos);
  CHECK_FALSE(fs::exists(root + "/every-old.yaml"));
}

TEST_CASE(
    "every shipped suite loads, and the replica's seeds and the pre-registered detection suite's "
    "test seeds are used by no other suite") {
  const fs::path dir = fs::path(TG_SOURCE_DIR) / "config/suites";
  std::map<std::string, std::set<long>> seeds;     // suite file -> its trial seeds
  std::map<std::string, std::set<long>> held_out;  // ... those of its held-out groups
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".yaml") continue;
    CAPTURE(e.path().string());
    tissueguard::run::Suite s;
    REQUIRE_NOTHROW(s = tissueguard::run::load_suite(e.path().string()));
    CHECK_FALSE(s.groups.empty());
    for (const auto& g : s.groups)
      for (long k = 0; k < g.trials; ++k) {
        seeds[e.path().filename().string()].insert(g.first_seed + k);
        if (!g.calibration) held_out[e.path().filename().string()].insert(g.first_seed + k);
      }
  }
  REQUIRE(seeds.count("replica.yaml") == 1);
  REQUIRE(seeds.count("paper.yaml") == 1);
  REQUIRE(seeds.count("detection.yaml") == 1);
  // The detection suite's calibration worlds may be studied elsewhere (the noise floor); its
  // test worlds are applied once and seen nowhere else.
  const std::map<std::string, std::set<long>> fresh = {
      {"replica.yaml", seeds["replica.yaml"]}, {"detection.yaml", held_out["detection.yaml"]}};
  for (const auto& [name, own] : fresh)
    for (const auto& [file, used] : seeds) {
      if (file == name) continue;
      CAPTURE(file);
      CAPTURE(name);
      for (long seed : own) CHECK(used.count(seed) == 0);
    }
}

TEST_CASE(
    "the detector's noise floor compares the spread within one world with the difference between "
    "outcomes, and is null without repeats") {
  using tissueguard::run::TrialResult;
  auto draw = [](const std::string& group, long seed, int d, bool ok, double u1) {
    TrialResult r;
    r.group = group;
    r.seed = seed;
    r.kind = d == 0 ? "ensemble" : "repeat";
    r.noise_draw = d;
    r.alone_success = ok;
    r.alone_distance_mm = ok ? 0.8 : 5.0;
    r.var0_position_mm2 = 10.0;
    r.u1_position_mm2 = u1;
    r.var0_rotation_rad = 0.01;
    r.u1_rotation_rad = 0.0;
    return r;
  };
  std::vector<TrialResult> rs = {draw("g", 1, 0, true, 1.0), draw("g", 2, 0, false, 11.0)};
  CHECK(tissueguard::run::detector_noise_json(rs).is_null());
  rs.push_back(draw("g", 1, 1, true, 3.0));
  rs.push_back(draw("g", 2, 1, true, 13.0));  // this draw of the failed world succeeds
  const json d = tissueguard::run::detector_noise_json(rs);
  CHECK(d["worlds"] == 2);
  CHECK(d["draws"] == 4);
  CHECK(d["outcome_disagreements"] == 1);
  const json& u = d["metrics"]["u1_position_mm2"];
  CHECK(u["within_world_sd"].get<double>() == doctest::Approx(std::sqrt(2.0)));
  CHECK(u["between_outcomes"].get<double>() == doctest::Approx(10.0));  // by the first draw
  CHECK(u["snr"].get<double>() == doctest::Approx(10.0 / std::sqrt(2.0)));
  CHECK(u["finished_worlds"] == 1);
  CHECK(u["failed_worlds"] == 1);
  CHECK(d["metrics"]["var0_position_mm2"]["within_world_sd"].get<double>() == doctest::Approx(0.0));
}

TEST_CASE("the AUROC table carries trivial baselines beside the detectors") {
  using tissueguard::run::TrialResult;
  std::vector<TrialResult> rs;
  for (int k = 0; k < 6; ++k) {
    TrialResult r;
    r.kind = "ensemble";
    r.alone_success = k < 3;
    r.alone_steps = k < 3 ? 5 : 20;  // the failures ran to the step limit
    r.var0_position_mm2 = 10.0 + k;
    r.u1_position_mm2 = -1.0;
    r.var0_rotation_rad = 0.01;
    r.u1_rotation_rad = 0.0;
    // The view closes its distance as the tool follows in the successes, not in the failures;
    // the last failure starts near the goal, where the view check does not judge.
    r.view_distance0_mm = k == 5 ? 2.0 : 10.0 - k;
    r.view_progress1 = k < 3 ? 0.9 : 0.1;
    rs.push_back(r);
  }
  const json a = tissueguard::run::auroc_json(rs);
  CHECK(a["baselines"]["steps_taken"].get<double>() == doctest::Approx(1.0));
  CHECK(a["baselines"]["raw_var1_position"].get<double>() == doctest::Approx(1.0));
  CHECK(a["baselines"]["view_distance0"].get<double>() == doctest::Approx(0.0));  // nearer
  CHECK(a["baselines"]["random"] == 0.5);
  CHECK(a["position"]["view_progress1"].get<double>() == doctest::Approx(1.0));
  CHECK(a["position"]["view_progress2"].is_null());  // none reached t = 2
}

TEST_CASE(
    "a suite whose group names would leave --out, repeat or miss is refused naming the field") {
  const fs::path dir = fs::temp_directory_path() / ("tg_eval_names_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string group =
      "scenario: " + std::string(TG_SOURCE_DIR) + "/config/scenarios/default.yaml";
  auto refusal = [&](const std::string& text) -> std::string {
    const std::string path = (dir / "suite.yaml").string();
    std::ofstream(path) << text;
    try {
      tissueguard::run::load_suite(path);
    } catch (const tissueguard::ConfigError& e) {
      return e.what();
    }
    return "";
  };
  for (const std::string& name :
       {std::string("../escape"), std::string("a/b"), std::string("."), std::string("..")}) {
    const std::string why =
        refusal("name: s\ngroups:\n  - {name: '" + name + "', " + group + "}\n");
    INFO(name << ": " << why);
    CHECK(why.find("suite.yaml:3") != std::string::npos);
    CHECK(why.find("groups[0].name") != std::string::npos);
  }
  std::string why =
      refusal("name: s\ngroups:\n  - {name: g, " + group + "}\n  - {name: g, " + group + "}\n");
  CHECK(why.find("groups[1].name") != std::string::npos);
  CHECK(why.find("'g'") != std::string::npos);
  why = refusal("name: s\nmc_groups: [g, typo]\ngroups:\n  - {name: g, " + group + "}\n");
  CHECK(why.find("mc_groups") != std::string::npos);
  CHECK(why.find("'typo'") != std::string::npos);
  // The names the project's suites use are plain ones and load.
  CHECK(refusal("name: s\nmc_groups: [in-distribution]\ngroups:\n  - {name: in-distribution, " +
                group + "}\n  - {name: ood grasp (10 mm), " + group + "}\n") == "");
  fs::remove_all(dir);
}

TEST_CASE("a suite's servo settings lie over its config's, and a bad one is refused by line") {
  const fs::path dir = fs::temp_directory_path() / ("tg_eval_servo_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "suite.yaml").string();
  const std::string head =
      "name: s\ngroups:\n  - {name: g, scenario: " + std::string(TG_SOURCE_DIR) +
      "/config/scenarios/default.yaml}\n";
  std::ofstream(path) << head << "servo:\n  limits: {max_translation_m: 0.02}\n  step_gain: 0.5\n";
  const tissueguard::run::Suite suite = tissueguard::run::load_suite(path);
  tissueguard::loop::ServoSettings servo;
  servo.max_steps = 7;
  tissueguard::run::apply_servo_overrides(suite, servo);
  CHECK(servo.limits.max_translation_m == doctest::Approx(0.02));
  CHECK(servo.step_gain == doctest::Approx(0.5));
  CHECK(servo.max_steps == 7);  // what the suite leaves out stays the config's
  auto refusal = [&](const std::string& servo_text) -> std::string {
    std::ofstream(path) << head << servo_text;
    try {
      tissueguard::run::load_suite(path);
    } catch (const tissueguard::ConfigError& e) {
      return e.what();
    }
    return "";
  };
  std::string why = refusal("servo:\n  limits:\n    max_translation_m: 0.5\n");
  CHECK(why.find("suite.yaml:6") != std::string::npos);  // the line of the bad value
  CHECK(why.find("servo.limits.max_translation_m") != std::string::npos);
  why = refusal("servo:\n  step_gian: 0.5\n");
  CHECK(why.find("servo.step_gian") != std::string::npos);
  why = refusal("servo:\n  meta_policy: {view_check: false}\n");
  CHECK(why.find("thresholds") != std::string::npos);
  CHECK(refusal("servo: 3\n").find("servo") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("the offline slope estimators read Var_p(t) as Var_p(0) plus the summed slopes") {
  using tissueguard::run::TrialResult;
  TrialResult r;
  r.var0_position_mm2 = 10.0;
  r.u1_position_mm2 = -2.0;
  r.slopes_position_mm2 = {-2.0, -4.0, 3.0};  // Var_p(t) = 10, 8, 4, 7
  const std::vector<double> v = tissueguard::run::position_variances(r);
  REQUIRE(v.size() == 4);
  CHECK(v[3] == doctest::Approx(7.0));
  // Least squares over t = 0..k: (V2 - V0) / 2, and (-1.5 V0 - 0.5 V1 + 0.5 V2 + 1.5 V3) / 5.
  CHECK(*tissueguard::run::variance_ls_slope(r, 1) == doctest::Approx(-2.0));  // u_p(1)
  CHECK(*tissueguard::run::variance_ls_slope(r, 2) == doctest::Approx(-3.0));
  CHECK(*tissueguard::run::variance_ls_slope(r, 3) == doctest::Approx(-1.3));
  CHECK_FALSE(tissueguard::run::variance_ls_slope(r, 4).has_value());  // not reached
  CHECK(*tissueguard::run::normalised_slope(r, 1) == doctest::Approx(-0.2));
  CHECK(*tissueguard::run::normalised_slope(r, 2) == doctest::Approx(-0.5));
  r.slopes_position_mm2.clear();  // a row from before u(t): u_p(1) alone
  CHECK(tissueguard::run::position_variances(r).size() == 2);
  CHECK_FALSE(tissueguard::run::variance_ls_slope(r, 2).has_value());
  r.var0_position_mm2.reset();
  CHECK(tissueguard::run::position_variances(r).empty());
}

namespace {
// Six trials whose u_p(1) ranks them backwards while the later spread ranks them right: the
// failures' spread falls at the first step and rises after it.
std::vector<tissueguard::run::TrialResult> slope_trials() {
  std::vector<tissueguard::run::TrialResult> rs;
  for (int k = 0; k < 6; ++k) {
    tissueguard::run::TrialResult r;
    const bool fails = k >= 3;
    r.alone_success = !fails;
    r.alone_steps = 5;
    r.var0_position_mm2 = 20.0;
    r.u1_position_mm2 = fails ? -3.0 - k : -1.0 - k;
    r.slopes_position_mm2 = {*r.u1_position_mm2, fails ? 8.0 : -2.0, fails ? 8.0 : -2.0};
    r.var0_rotation_rad = 0.01;
    r.u1_rotation_rad = 0.0;
    r.view_distance0_mm = 10.0;
    r.alone_node_distance_mm = fails ? 20.0 : 1.0;  // gross failures and clear successes
    rs.push_back(r);
  }
  return rs;
}
}  // namespace

TEST_CASE("the AUROC table carries the offline slope estimators beside u_p(1)") {
  const json a = tissueguard::run::auroc_json(slope_trials());
  CHECK(a["position"]["slope_u1"].get<double>() == doctest::Approx(0.0));
  CHECK(a["position"]["slope_ls2"].get<double>() == doctest::Approx(1.0));
  CHECK(a["position"]["slope_ls3"].get<double>() == doctest::Approx(1.0));
  CHECK(a["position"]["slope_u1_normalised"].get<double>() == doctest::Approx(0.0));
  CHECK(a["position"]["slope_u2_normalised"].get<double>() == doctest::Approx(1.0));
  CHECK(a["position"]["slope_ls2_ci95"].is_array());
}

TEST_CASE("the lever table judges each early score on both labels against the trivial ones") {
  const json l = tissueguard::run::levers_json(slope_trials());
  std::map<std::string, json> by;
  for (const auto& row : l["levers"]) by[row["score"].get<std::string>()] = row;
  REQUIRE(by.count("slope_ls2"));
  const json& ls2 = by["slope_ls2"];
  CHECK(ls2["known_at_step"] == 2);
  CHECK(ls2["gross"]["auroc"].get<double>() == doctest::Approx(1.0));
  CHECK(ls2["gross"]["failures"] == 3);
  CHECK(ls2["camera"]["auroc"].get<double>() == doctest::Approx(1.0));
  // Every view distance is the same: the best trivial score known by t = 2 ranks at 0.5.
  CHECK(ls2["gross"]["difference"].get<double>() == doctest::Approx(0.5));
  CHECK(ls2["gross"]["beats_baseline"] == true);
  // u_p(1) ranks them backwards: it does not beat a coin.
  CHECK(by["u_p1"]["gross"]["auroc"].get<double>() == doctest::Approx(0.0));
  CHECK(by["u_p1"]["gross"]["beats_baseline"] == false);
  // Steps taken is known only at the end and never a baseline for an early score.
  CHECK(by["steps_taken"]["known_at_step"].is_null());
  CHECK(by["steps_taken"]["trivial"] == true);
  CHECK(ls2["gross"]["baseline"] != "steps_taken");
  CHECK(by["random"]["camera"]["auroc"].get<double>() == doctest::Approx(0.5));
}

TEST_CASE("lead time sets the gross failures' requests against their irreversible steps") {
  using tissueguard::run::TrialResult;
  auto gross = [](std::optional<int> irreversible, std::optional<int> request) {
    TrialResult r;
    r.alone_node_distance_mm = 20.0;
    r.alone_steps = 20;
    r.irreversible_step = irreversible;
    r.requested = request.has_value();
    r.requested_at_step = request;
    return r;
  };
  std::vector<TrialResult> rs = {gross(8, 2),  gross(8, 8),  gross(5, 9),
                                 gross(6, {}), gross({}, 3), gross({}, {})};
  TrialResult old = gross(4, 1);
  old.irreversible_recorded = false;  // a row from before the step was recorded
  rs.push_back(old);
  TrialResult ok;  // a clear success: no irreversible step
  ok.alone_node_distance_mm = 1.0;
  ok.alone_steps = 6;
  rs.push_back(ok);
  const json l = tissueguard::run::lead_time_json(rs);
  CHECK(l["gross_failures"] == 7);
  CHECK(l["not_recorded"] == 1);
  CHECK(l["with_irreversible_step"] == 4);
  CHECK(l["requested_before"] == 1);
  CHECK(l["requested_at"] == 1);
  CHECK(l["requested_after"] == 1);
  CHECK(l["not_requested"] == 1);
  CHECK(l["without_irreversible_step"] == 2);
  CHECK(l["without_irreversible_step_requested"] == 1);
  CHECK(l["other_classes_with_irreversible_step"] == 0);
  CHECK(l["lead_steps"]["n"] == 3);
  CHECK(l["lead_steps"]["median"].get<double>() == doctest::Approx(0.0));  // 6, 0, -4
  CHECK(l["trials"][0]["lead_steps"] == 6);
  TrialResult robot;  // no ground truth
  CHECK(tissueguard::run::lead_time_json({robot}).is_null());
}

namespace {
// An alone run's record: step lines with the given node distances (step = t), the spread
// falling by 2 mm² a step, then its summary (the tear, the state after the last command).
void write_alone_record(const fs::path& path, const std::vector<double>& nodes, int steps,
                        double final_nodes, std::optional<int> torn_at) {
  fs::create_directories(path.parent_path());
  std::ofstream o(path);
  for (std::size_t t = 0; t < nodes.size(); ++t) {
    tissueguard::io::StepRecord s;
    s.step = s.t = static_cast<int>(t);
    s.p_hat_mm = Eigen::Vector3d(3.0, 4.0, 0.0);
    s.var_p_mm2 = 20.0 - 2.0 * static_cast<double>(t);
    if (t > 0) s.u_p_mm2 = -2.0, s.u_r_rad = 0.0;
    s.node_distance_mm = nodes[t];
    o << tissueguard::io::to_json(s).dump() << "\n";
  }
  tissueguard::io::EpisodeSummary sum;
  sum.steps = steps;
  sum.final_node_distance_mm = final_nodes;
  sum.tissue_torn = torn_at.has_value();
  sum.tissue_torn_at_step = torn_at;
  o << json{{"kind", "summary"}, {"summary", tissueguard::io::to_json(sum)}}.dump() << "\n";
}
}  // namespace

TEST_CASE("the alone record gives u(t), |p-hat(0)| and the irreversible step from its nodes") {
  const fs::path dir = fs::temp_directory_path() / ("tg_eval_alone_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const fs::path rec = dir / "episode.jsonl";
  tissueguard::run::TrialResult r;
  // The nodes close to 8 mm, then move away; the state after the last command is the farthest.
  write_alone_record(rec, {30, 20, 10, 8, 12}, 5, 16.0, std::nullopt);
  tissueguard::run::read_alone_record(rec.string(), r);
  CHECK(r.slopes_position_mm2.size() == 4);
  CHECK(*r.p_hat0_mm == doctest::Approx(5.0));
  CHECK(r.irreversible_recorded);
  CHECK(r.irreversible_step == 5);  // 16 mm after the fifth command: 8 mm farther than 8
  // Torn at step 2: irreversible there.
  write_alone_record(rec, {30, 20, 10, 8, 12}, 5, 16.0, 2);
  tissueguard::run::read_alone_record(rec.string(), r);
  CHECK(r.irreversible_step == 2);
  // A stall: none.
  write_alone_record(rec, {30, 20, 10, 8, 8.5}, 5, 8.4, std::nullopt);
  tissueguard::run::read_alone_record(rec.string(), r);
  CHECK_FALSE(r.irreversible_step.has_value());
  // Var_p(t) from Var_p(0) and the slopes read is the step lines' own (20 - 2 t).
  r.var0_position_mm2 = 20.0;
  const std::vector<double> v = tissueguard::run::position_variances(r);
  REQUIRE(v.size() == 5);
  CHECK(v[4] == doctest::Approx(12.0));
  // A robot's record has no nodes: recorded, and never known to be irreversible.
  {
    std::ofstream o(rec);
    tissueguard::io::StepRecord st;
    o << tissueguard::io::to_json(st).dump() << "\n";
  }
  r.irreversible_step = 3;
  tissueguard::run::read_alone_record(rec.string(), r);
  CHECK(r.irreversible_recorded);
  CHECK_FALSE(r.irreversible_step.has_value());
  fs::remove_all(dir);
}

TEST_CASE(
    "a rescore of a run from before the irreversible step reads it from the alone record, with "
    "only the checks its thresholds file names") {
  const fs::path dir =
      fs::temp_directory_path() / ("tg_eval_backfill_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  std::vector<tissueguard::run::TrialResult> rs;
  for (int k = 0; k < 2; ++k) {
    tissueguard::run::TrialResult r;
    r.group = "g";
    r.scenario = "s.yaml";
    r.seed = k;
    r.alone_success = k == 0;
    r.alone_steps = 5;
    r.alone_step_limited = k == 1;
    r.alone_converged = k == 0;
    r.alone_node_distance_mm = k == 0 ? 1.0 : 16.0;
    r.var0_position_mm2 = 20.0;
    r.u1_position_mm2 = -2.0;
    r.u1_rotation_rad = 0.0;
    r.run_dir = (dir / "trials" / std::to_string(k)).string();
    // The failure's view does not approach the goal: a view check would request it at t = 1,
    // and there is no surgeon run for that. The thresholds file below leaves the view check
    // out, so it is off, whatever the default configuration's calibration turns on.
    r.view_distance0_mm = 10.0;
    r.view_progress1 = k == 0 ? 1.0 : 0.0;
    write_alone_record(
        fs::path(r.run_dir) / "alone" / "episode.jsonl",
        k == 0 ? std::vector<double>{30, 20, 10, 5, 2} : std::vector<double>{30, 20, 10, 8, 12}, 5,
        k == 0 ? 1.0 : 16.0, std::nullopt);
    rs.push_back(r);
  }
  tissueguard::run::RunInfo info;
  info.suite = "sample";
  info.suite_file = "sample.yaml";
  info.groups = {"g"};
  info.success_chamfer_mm = 1.5;
  const fs::path run = dir / "run";
  tissueguard::run::write_run(rs, info, run.string());
  // Strip the keys, as a run from before them has its rows.
  std::string rows;
  {
    std::ifstream in(run / "trials.jsonl");
    for (std::string line; std::getline(in, line);) {
      json j = json::parse(line);
      j.erase("irreversible_step");
      j.erase("p_hat0_mm");
      rows += j.dump() + "\n";
    }
  }
  std::ofstream(run / "trials.jsonl") << rows;
  CHECK_FALSE(tissueguard::run::read_trials(run.string())[1].irreversible_recorded);
  const fs::path th = dir / "t.yaml";
  std::ofstream(th) << "meta_policy:\n  mode: position\n  position_threshold_mm2: 100\n"
                       "  rotation_threshold_rad: 1\n";
  tissueguard::run::rescore_run(run.string(), th.string(), (dir / "out").string());
  const auto back = tissueguard::run::read_trials((dir / "out").string());
  CHECK(back[0].irreversible_recorded);
  CHECK_FALSE(back[0].irreversible_step.has_value());
  CHECK(back[1].irreversible_step == 5);
  CHECK(*back[1].p_hat0_mm == doctest::Approx(5.0));
  const json s = json::parse(std::ifstream(dir / "out" / "summary.json"));
  CHECK(s["lead_time"]["with_irreversible_step"] == 1);
  CHECK(s["lead_time"]["not_requested"] == 1);
  fs::remove_all(dir);
}

namespace {
// A run of the worlds `seeds` of group g (alone records with a header naming `ensemble`'s
// manifest and a step limit of `max_translation_m`), written as eval writes one.
fs::path pool_run(const fs::path& dir, const std::string& name, const std::vector<long>& seeds,
                  const std::string& ensemble, double max_translation_m) {
  std::vector<tissueguard::run::TrialResult> rs;
  for (long seed : seeds) {
    tissueguard::run::TrialResult r;
    r.group = "g";
    r.scenario = "s.yaml";
    r.seed = seed;
    r.alone_success = seed % 2 == 0;
    r.alone_steps = 5;
    r.alone_converged = true;
    r.alone_node_distance_mm = r.alone_success ? 1.0 : 9.0;
    r.u1_position_mm2 = r.alone_success ? -3.0 : 2.0;
    r.u1_rotation_rad = 0.0;
    r.surgeon_success = true;
    r.surgeon_node_distance_mm = 0.5;
    r.run_dir = (dir / name / "trials" / ("g_" + std::to_string(seed))).string();
    const fs::path rec = fs::path(r.run_dir) / "alone" / "episode.jsonl";
    write_alone_record(rec, {20, 10, 5, 3, r.alone_success ? 1.0 : 9.0}, 5,
                       r.alone_success ? 1.0 : 9.0, std::nullopt);
    tissueguard::io::EpisodeHeader h;
    h.policy = "DeformerNet ensemble of 5, from /somewhere (manifest crc32 " + ensemble + ")";
    h.max_translation_m = max_translation_m;
    h.max_rotation_rad = 0.5236;
    h.max_steps = 20;
    h.termination_mm = 1.0;
    std::ifstream in(rec);
    const std::string body((std::istreambuf_iterator<char>(in)), {});
    in.close();
    std::ofstream(rec) << tissueguard::io::to_json(h).dump() << "\n" << body;
    rs.push_back(r);
  }
  tissueguard::run::RunInfo info;
  info.suite = name;
  info.suite_file = name + ".yaml";
  info.groups = {"g"};
  info.group_info = {
      {"g", {{"policy", "ensemble"}, {"scenario", "s.yaml"}, {"calibration", false}}}};
  info.success_chamfer_mm = 1.5;
  tissueguard::run::write_run(rs, info, (dir / name).string());
  return dir / name;
}
}  // namespace

TEST_CASE("a rescore pools runs of other worlds made alike, and refuses any that differ") {
  const fs::path dir = fs::temp_directory_path() / ("tg_eval_pool_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const fs::path a = pool_run(dir, "a", {1, 2, 3, 4}, "aaaa0001", 0.010);
  const fs::path b = pool_run(dir, "b", {5, 6, 7, 8, 9, 10}, "aaaa0001", 0.010);
  const fs::path th = dir / "t.yaml";
  std::ofstream(th) << "meta_policy:\n  mode: position\n  position_threshold_mm2: 0\n"
                       "  rotation_threshold_rad: 1\n";
  const auto pooled =
      tissueguard::run::rescore_run(a.string(), th.string(), (dir / "ab").string(), {b.string()});
  CHECK(pooled.size() == 10);
  const json s = json::parse(std::ifstream(dir / "ab" / "summary.json"));
  CHECK(s["trials"] == 10);
  CHECK(s["severity"]["classes"]["gross_failure"]["trials"] == 5);  // the odd seeds of both
  CHECK(s["severity"]["classes"]["gross_failure"]["handed_over_by_step_2"] == 5);
  CHECK(s["suite"] == "a + b");
  CHECK(s["loop"]["max_translation_m"].get<double>() == doctest::Approx(0.010));  // the records'
  // Each sample's own figures beside the pool's: a's 2 gross failures, b's 3, all handed over.
  REQUIRE(s["samples"].size() == 2);
  CHECK(s["samples"][0]["trials"] == 4);
  CHECK(s["samples"][1]["trials"] == 6);
  CHECK(s["samples"][1]["classes"]["gross_failure"]["trials"] == 3);
  CHECK(s["samples"][0]["goals"][0].get<double>() == doctest::Approx(1.0));
  tissueguard::run::write_report((dir / "ab").string(), (dir / "docs").string(), "test");
  std::ifstream page(dir / "docs" / "RESULTS.md");
  const std::string md((std::istreambuf_iterator<char>(page)), {});
  CHECK(md.find("| goal | measured | `" + a.string() + "` (4) | `" + b.string() +
                "` (6) | met |") != std::string::npos);
  CHECK(md.find("| 1.000 (2 of 2) | 1.000 (3 of 3) |") != std::string::npos);
  auto refusal = [&](const fs::path& other, const std::string& out) -> std::string {
    try {
      tissueguard::run::rescore_run(a.string(), th.string(), (dir / out).string(),
                                    {other.string()});
    } catch (const tissueguard::FormatError& e) {
      return e.what();
    }
    return "";
  };
  CHECK(refusal(a, "aa").find("both have the trial g seed 1") != std::string::npos);
  const fs::path other_net = pool_run(dir, "c", {11}, "bbbb0002", 0.010);
  CHECK(refusal(other_net, "ac").find("another ensemble ran") != std::string::npos);
  const fs::path other_step = pool_run(dir, "d", {12}, "aaaa0001", 0.020);
  CHECK(refusal(other_step, "ad").find("other settings") != std::string::npos);
  fs::remove_all(dir);
}
