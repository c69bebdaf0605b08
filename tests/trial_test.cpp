// The trial row (trials.jsonl): what is written is read back, and a row without a key the
// writer always writes is refused naming the file, the trial and the key.
#include "tissueguard/run/trial.h"

#include <doctest/doctest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "tissueguard/core/error.h"

using nlohmann::json;
using tissueguard::run::TrialResult;
namespace fs = std::filesystem;

namespace {
TrialResult sample_trial() {
  TrialResult r;
  r.group = "in-distribution";
  r.scenario = "s.yaml";
  r.seed = 21;
  r.alone_distance_mm = 2.5;
  r.alone_steps = 4;
  r.alone_converged = true;
  r.u1_position_mm2 = -0.5;
  r.u1_rotation_rad = -0.7;
  r.slopes_position_mm2 = {-0.5, -0.2};
  r.slopes_rotation_rad = {-0.7, -0.1};
  r.var0_position_mm2 = 3.0;
  r.requested = true;
  r.requested_at_step = 1;
  r.surgeon_success = true;
  r.surgeon_handover_step = 1;
  r.surgeon_distance_mm = 0.7;
  r.system_success = true;
  r.system_distance_mm = 0.7;
  r.run_dir = "trials/in-distribution_21";
  return r;
}
}  // namespace

TEST_CASE("a trial row read back is the trial written") {
  TrialResult r = sample_trial();
  r.mc_rate = 0.5;
  r.mc_of_group = "in-distribution";
  r.kind = "mc_dropout";
  r.noise_draw = 2;
  const json row = tissueguard::run::trial_to_json(r);
  const TrialResult back = tissueguard::run::trial_from_json(row, "t.jsonl: trial 1");
  CHECK(tissueguard::run::trial_to_json(back) == row);
  CHECK(back.mc_rate == 0.5);
  CHECK(back.noise_draw == 2);
  CHECK_FALSE(back.alone_distance_sampled_mm.has_value());
}

TEST_CASE("a distance written as null reads back as not measured (NaN)") {
  json row = tissueguard::run::trial_to_json(sample_trial());
  row["alone_distance_mm"] = nullptr;
  CHECK(std::isnan(tissueguard::run::trial_from_json(row, "t").alone_distance_mm));
}

TEST_CASE(
    "a trial row without a key the writer always writes names the file, the trial and the key") {
  const fs::path dir = fs::temp_directory_path() / ("tg_trial_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  json row = tissueguard::run::trial_to_json(sample_trial());
  {
    std::ofstream o(dir / "trials.jsonl");
    o << row.dump() << "\n";
    row.erase("var_final_position_mm2");  // renamed, or left out: never read as "none"
    row["var_final_p_mm2"] = 1.0;
    o << row.dump() << "\n";
  }
  std::string why;
  try {
    tissueguard::run::read_trials(dir.string());
  } catch (const tissueguard::FormatError& e) {
    why = e.what();
  }
  CHECK(why == (dir / "trials.jsonl").string() + ": trial 2: var_final_position_mm2: missing");
  fs::remove_all(dir);
}

TEST_CASE("a trial's severity is judged on the surface nodes, with the cut points of the floors") {
  using tissueguard::run::Severity;
  using tissueguard::run::severity;
  TrialResult r = sample_trial();
  CHECK(severity(r) == Severity::kUnknown);  // no ground truth: a robot trial
  CHECK_FALSE(tissueguard::run::node_success(r).has_value());
  r.alone_node_distance_mm = 2.9;
  CHECK(severity(r) == Severity::kClearSuccess);
  CHECK(tissueguard::run::node_success(r) == true);
  r.alone_node_distance_mm = 3.1;  // the camera may pass it; the nodes are off
  CHECK(severity(r) == Severity::kNearMiss);
  CHECK(tissueguard::run::node_success(r) == false);
  r.alone_node_distance_mm = 5.1;
  CHECK(severity(r) == Severity::kGrossFailure);
  r.alone_node_distance_mm = 1.0;
  r.alone_torn = true;  // a tear is gross wherever the nodes are
  CHECK(severity(r) == Severity::kGrossFailure);
  r.alone_torn = false;
  r.alone_step_limited = true;  // out of steps near the goal: the robot did not know it was done
  CHECK(severity(r) == Severity::kNearMiss);
  r.alone_node_distance_mm = 4.0;  // out of steps and not near: gross
  CHECK(severity(r) == Severity::kGrossFailure);
  CHECK(tissueguard::run::trial_to_json(r)["severity"] == "gross_failure");
}

TEST_CASE("the view check's scores read back, and a row from before them reads as unknown") {
  TrialResult r = sample_trial();
  r.view_distance0_mm = 12.0;
  r.view_progress1 = 0.8;
  json row = tissueguard::run::trial_to_json(r);
  CHECK(row["view_progress2"].is_null());
  const TrialResult back = tissueguard::run::trial_from_json(row, "t");
  CHECK(back.view_distance0_mm == 12.0);
  CHECK(back.view_progress1 == 0.8);
  CHECK_FALSE(back.view_progress2.has_value());
  row.erase("view_distance0_mm");
  row.erase("view_progress1");
  row.erase("view_progress2");
  const TrialResult older = tissueguard::run::trial_from_json(row, "t");
  CHECK_FALSE(older.view_distance0_mm.has_value());
  CHECK_FALSE(older.view_progress1.has_value());
}

TEST_CASE("a failure becomes irreversible where the nodes move away past the rise, or it tears") {
  using tissueguard::run::irreversible_step;
  using tissueguard::run::kIrreversibleRiseMm;
  using tissueguard::run::NodeSample;
  // Closest at step 3 (8 mm); step 5 is beyond the gross cut and more than the rise above it.
  const std::vector<NodeSample> away = {{0, 30}, {1, 20}, {2, 10}, {3, 8}, {4, 12}, {5, 15}};
  CHECK(irreversible_step(away, std::nullopt) == 5);
  // Exactly the rise above the closest is not past it.
  CHECK_FALSE(irreversible_step({{0, 20}, {1, 8}, {2, 8 + kIrreversibleRiseMm}}, std::nullopt));
  // A rise near the goal that stays within the gross cut: the loop can still come back.
  CHECK_FALSE(irreversible_step({{0, 20}, {1, 0.2}, {2, 4.9}}, std::nullopt));
  // A rise beyond the gross cut from near the goal counts.
  CHECK(irreversible_step({{0, 20}, {1, 0.2}, {2, 6.5}}, std::nullopt) == 2);
  // A stall short of the goal never moves away: no irreversible step.
  CHECK_FALSE(irreversible_step({{0, 20}, {1, 10}, {2, 6}, {3, 6.5}, {4, 7}}, std::nullopt));
  // The tear is irreversible, unless the nodes had already moved away before it.
  CHECK(irreversible_step({{0, 20}, {1, 18}, {2, 17}, {3, 140}}, 3) == 3);
  CHECK(irreversible_step(away, 9) == 5);
  CHECK(irreversible_step(away, 4) == 4);
  CHECK(irreversible_step({}, 2) == 2);  // torn, no node samples
}

TEST_CASE("the irreversible step and |p-hat(0)| read back, and a row from before them says so") {
  TrialResult r = sample_trial();
  r.irreversible_step = 7;
  r.p_hat0_mm = 42.0;
  json row = tissueguard::run::trial_to_json(r);
  TrialResult back = tissueguard::run::trial_from_json(row, "t");
  CHECK(back.irreversible_step == 7);
  CHECK(back.irreversible_recorded);
  CHECK(back.p_hat0_mm == 42.0);
  row["irreversible_step"] = nullptr;  // recorded: it never became irreversible
  back = tissueguard::run::trial_from_json(row, "t");
  CHECK_FALSE(back.irreversible_step.has_value());
  CHECK(back.irreversible_recorded);
  row.erase("irreversible_step");
  row.erase("p_hat0_mm");
  back = tissueguard::run::trial_from_json(row, "t");
  CHECK_FALSE(back.irreversible_recorded);
  CHECK_FALSE(back.p_hat0_mm.has_value());
  row["irreversible_step"] = "seven";
  std::string why;
  try {
    tissueguard::run::trial_from_json(row, "t.jsonl: trial 1");
  } catch (const tissueguard::FormatError& e) {
    why = e.what();
  }
  CHECK(why.find("t.jsonl: trial 1: irreversible_step") == 0);
}
