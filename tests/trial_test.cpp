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
