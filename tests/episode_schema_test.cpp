#include "tissueguard/io/episode_schema.h"

#include <doctest/doctest.h>

#include "tissueguard/core/error.h"

using namespace tissueguard;

TEST_CASE("the header reads back what was written, and a record of another format is refused") {
  io::EpisodeHeader h;
  h.config_file = "config/dvrk.yaml";
  h.backend = "dvrk";
  h.trial_seed = 4294967295ULL;
  h.meta_mode = "either";
  h.meta_steps = "list";
  h.meta_step_list = {1, 4};
  h.position_threshold_mm2 = -0.31;
  h.completion_check = true;
  h.completion_threshold_mm2 = 1.8;
  h.progress_check = true;
  h.progress_min_ratio = 0.45;
  h.view_check = true;
  h.view_min_ratio = 0.55;
  h.view_min_distance_mm = 3.0;
  h.view_last_step = 2;
  h.thresholds_file = "/opt/lab/thresholds-psm1.yaml";
  h.goal_file = "goals/goal-001.pcd";
  h.goal_captured_at = "2026-12-15T09:30:00Z";
  h.max_steps = 20;
  const nlohmann::json j = io::to_json(h);
  CHECK(j["kind"] == "header");
  CHECK(j["format"] == io::kEpisodeFormat);
  const io::EpisodeHeader r = io::header_from_json(j, "rec:1");
  CHECK(r.backend == "dvrk");
  CHECK(r.trial_seed == 4294967295ULL);
  CHECK(r.meta_mode == "either");
  CHECK(r.meta_steps == "list");
  CHECK(r.meta_step_list == std::vector<int>{1, 4});
  CHECK(r.position_threshold_mm2 == doctest::Approx(-0.31));
  CHECK(r.completion_check);
  CHECK(r.completion_threshold_mm2 == doctest::Approx(1.8));
  CHECK(r.progress_check);
  CHECK(r.progress_min_ratio == doctest::Approx(0.45));
  CHECK(r.view_check);
  CHECK(r.view_min_ratio == doctest::Approx(0.55));
  CHECK(r.view_min_distance_mm == doctest::Approx(3.0));
  CHECK(r.view_last_step == 2);
  nlohmann::json older = j;  // a record from before the view check: off
  older["meta_policy"].erase("view_check");
  CHECK_FALSE(io::header_from_json(older, "rec:1").view_check);
  CHECK(r.thresholds_file == "/opt/lab/thresholds-psm1.yaml");
  CHECK(r.goal_file == "goals/goal-001.pcd");
  CHECK(r.max_steps == 20);
  nlohmann::json other = j;
  other["format"] = "tissueguard-episode/0";
  CHECK_THROWS_WITH_AS(io::header_from_json(other, "rec:1"), doctest::Contains("rec:1: format"),
                       FormatError);
  other = j;
  other.erase("backend");
  CHECK_THROWS_WITH_AS(io::header_from_json(other, "rec:1"), doctest::Contains("'backend'"),
                       FormatError);
}

TEST_CASE("the summary keeps unknowns unknown: NaN and missing values read back as such") {
  io::EpisodeSummary s;
  s.steps = 7;
  s.requested_at_step = 1;
  s.success = false;
  s.final_distance_mm = 2.5;
  s.u1_p_mm2 = -0.2;
  s.var0_p_mm2 = 12.0;
  s.var_final_p_mm2 = 0.75;
  s.progress1 = 0.62;
  s.view_distance0_mm = 12.5;
  s.view_progress1 = 0.9;
  s.handover.push_back({3, "AUTONOMOUS", "DONE", "converged", "|p-hat| below 1 mm", 4.5});
  s.interrupted = "SIGINT";
  const nlohmann::json j = io::to_json(s);
  CHECK(j["final_node_distance_mm"].is_null());  // NaN is written as null, never as a number
  CHECK(j["u1_r_rad"].is_null());
  const io::EpisodeSummary r = io::summary_from_json(j, "summary.json");
  CHECK(r.steps == 7);
  CHECK(r.requested_at_step == 1);
  REQUIRE(r.success.has_value());
  CHECK_FALSE(*r.success);
  CHECK(r.final_distance_mm == doctest::Approx(2.5));
  CHECK(std::isnan(r.final_node_distance_mm));
  CHECK(r.u1_p_mm2 == doctest::Approx(-0.2));
  CHECK(std::isnan(r.u1_r_rad));
  CHECK(r.var_final_p_mm2 == doctest::Approx(0.75));
  CHECK(r.progress1 == doctest::Approx(0.62));
  CHECK(r.view_distance0_mm == doctest::Approx(12.5));
  CHECK(r.view_progress1 == doctest::Approx(0.9));
  CHECK(std::isnan(r.view_progress2));  // not reached: unknown, written as null
  CHECK(j["view_progress2"].is_null());
  CHECK(r.converged());
  CHECK(r.interrupted == "SIGINT");
  nlohmann::json unknown = j;
  unknown["success"] = nullptr;
  unknown["requested_at_step"] = nullptr;
  const io::EpisodeSummary u = io::summary_from_json(unknown, "summary.json");
  CHECK_FALSE(u.success.has_value());
  CHECK_FALSE(u.requested_at_step.has_value());
  unknown.erase("var_final_p_mm2");  // summaries from before the completion check
  CHECK(std::isnan(io::summary_from_json(unknown, "summary.json").var_final_p_mm2));
  unknown.erase("progress1");  // and before the progress check
  CHECK(std::isnan(io::summary_from_json(unknown, "summary.json").progress1));
  unknown.erase("view_progress1");  // and before the view check
  CHECK(std::isnan(io::summary_from_json(unknown, "summary.json").view_progress1));
  CHECK_THROWS_AS(io::summary_from_json(nlohmann::json::array(), "summary.json"), FormatError);
}

TEST_CASE("a step line reads back what was written, with u(t) unknown at t = 0") {
  io::StepRecord s;
  s.time_s = 12.5;
  s.step = 3;
  s.t = 0;
  s.state = "AUTONOMOUS";
  s.frame_index = 7;
  s.frame_sequence = 42;
  s.points.kept = 5000;
  s.members = {{Eigen::Vector3d(1, 2, 3), Eigen::Matrix3d::Identity()},
               {Eigen::Vector3d(-1, 0, 0.5), Eigen::Matrix3d::Identity()}};
  s.p_hat_mm = {0, 1, 1.75};
  s.var_p_mm2 = 4.25;
  s.view_distance_mm = 11.25;
  s.checked = true;
  s.reason = "t = 0";
  s.timings_ms.decision = 3.5;
  s.measured.position_m = {0.01, -0.02, 0.05};
  s.grasps_m = {Eigen::Vector3d(0, 0, 0.02)};
  s.command.kind = "servo";
  Pose goal;
  goal.position_m = {0.011, -0.02, 0.05};
  s.command.goal = goal;
  s.command.note = "translation clamped";
  const nlohmann::json j = io::to_json(s);
  CHECK(j["kind"] == "step");
  CHECK(j["u_p_mm2"].is_null());
  const io::StepRecord r = io::step_from_json(j, "rec:5");
  CHECK(r.step == 3);
  CHECK(r.frame_index == 7);
  CHECK(r.points.kept == 5000);
  REQUIRE(r.members.size() == 2);
  CHECK(r.members[1].translation_mm == Eigen::Vector3d(-1, 0, 0.5));
  CHECK(r.p_hat_mm == Eigen::Vector3d(0, 1, 1.75));
  CHECK(r.var_p_mm2 == 4.25);
  CHECK_FALSE(r.u_p_mm2.has_value());
  REQUIRE(r.view_distance_mm.has_value());
  CHECK(*r.view_distance_mm == 11.25);
  CHECK_FALSE(r.node_distance_mm.has_value());  // not the simulator: no ground truth
  CHECK(j["node_distance_mm"].is_null());
  CHECK(r.checked);
  CHECK(r.timings_ms.decision == 3.5);
  CHECK(r.measured.position_m == s.measured.position_m);
  REQUIRE(r.command.goal.has_value());
  CHECK(r.command.goal->position_m == goal.position_m);
  CHECK(r.command.note == "translation clamped");
  CHECK(io::to_json(r) == j);
}

TEST_CASE("a step line without its decision or with a bad pose is refused with the place named") {
  io::StepRecord s;
  s.command.kind = "hold";
  nlohmann::json j = io::to_json(s);
  j.erase("decision");
  CHECK_THROWS_WITH_AS(io::step_from_json(j, "rec:9"), doctest::Contains("rec:9"), FormatError);
  j = io::to_json(s);
  j["measured"]["position_m"] = {1, 2};
  CHECK_THROWS_WITH_AS(io::step_from_json(j, "rec:9"), doctest::Contains("measured"), FormatError);
  j = io::to_json(s);
  j.erase("grasps_m");
  CHECK_THROWS_WITH_AS(io::step_from_json(j, "rec:9"), doctest::Contains("grasps_m"), FormatError);
}

TEST_CASE("a field of the wrong type anywhere in a line is a FormatError naming the line") {
  io::EpisodeHeader h;
  h.backend = "sim";
  nlohmann::json header = io::to_json(h);
  header["policy"] = 5;
  CHECK_THROWS_WITH_AS(io::header_from_json(header, "e.jsonl:1"),
                       doctest::Contains("e.jsonl:1: a field has the wrong type"), FormatError);
  header = io::to_json(h);
  header["meta_policy"]["mode"] = nlohmann::json::array();
  CHECK_THROWS_AS(io::header_from_json(header, "e.jsonl:1"), FormatError);
  io::EpisodeSummary s;
  nlohmann::json summary = io::to_json(s);
  summary["final_state"] = 3.5;
  CHECK_THROWS_AS(io::summary_from_json(summary, "e.jsonl:9"), FormatError);
  CHECK(io::kind_of({{"kind", 7}}).empty());
  CHECK(io::kind_of(nlohmann::json::array()).empty());
  CHECK(io::kind_of({{"kind", "step"}}) == "step");
}
