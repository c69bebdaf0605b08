// End-to-end runs of `tissueguard headless` on the simulated backend (real Bullet FEM,
// real camera rendering, real LibTorch ensemble). The ensemble here has random weights:
// these tests check the loop's mechanics and safety, not the policy's skill; thresholds
// are forced in the scripts where a request is needed.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>

#include "binary_support.h"
#include "random_ensemble_config.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/io/episode_record.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::string kRoot = "/tmp/tg_headless_test";
// A script line that keeps every trial autonomous (no threshold can be crossed).
const std::string kNeverRequest =
    "meta_policy: {mode: both, position_threshold_mm2: 1000000, rotation_threshold_rad: 10}\n";

std::string test_config() {
  // Random members barely move: without this the episode "converges" at t = 0.
  static const std::string path = tg_test_support::random_ensemble_config(
      kRoot, 3, 7, {{"termination_mm: 1.0", "termination_mm: 0.0"}});
  return path;
}

struct Run {
  int status;
  std::string out;
  json summary;
  std::vector<json> record;
};

Run headless(const std::string& name, const std::string& script_body,
             const std::string& config = "") {
  const std::string dir = kRoot + "/" + name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string script = dir + ".yaml";
  std::ofstream(script) << "config: " << (config.empty() ? test_config() : config) << "\n"
                        << script_body;
  const std::string cmd = std::string(std::getenv("TG_BIN")) + " headless --script " + script +
                          " --out " + dir + " 2>&1";
  Run r;
  const auto ran = tg_test_support::run_shell(cmd);
  r.out = ran.output;
  r.status = ran.status;
  if (fs::exists(dir + "/summary.json"))
    r.summary = json::parse(std::ifstream(dir + "/summary.json"));
  if (fs::exists(dir + "/episode.jsonl"))
    r.record = tissueguard::io::read_episode_record(dir + "/episode.jsonl");
  return r;
}

std::vector<json> lines_of(const std::vector<json>& record, const std::string& kind) {
  std::vector<json> out;
  for (const auto& l : record)
    if (l["kind"] == kind) out.push_back(l);
  return out;
}

int commands_after_first_request(const std::vector<json>& record) {
  bool requested = false;
  int commands = 0;
  for (const auto& l : record) {
    if (l["kind"] == "transition" && l["to"] == "REQUESTED") requested = true;
    if (requested && l["kind"] == "step" && l["command"]["kind"] == "servo") ++commands;
  }
  return commands;
}

}  // namespace

TEST_CASE("a request that is never acknowledged keeps the arm held and commands nothing") {
  auto r = headless("never_ack",
                    "scenario: config/scenarios/default.yaml\ntrial_seed: 2001\nsurgeon: none\n"
                    "max_ticks: 30\nmeta_policy: {mode: either, position_threshold_mm2: -1000000, "
                    "rotation_threshold_rad: -10}\n"
                    "expect: {request: true, request_by_step: 1, final_state: REQUESTED, "
                    "max_steps_after_request: 0}\n");
  INFO(r.out);
  CHECK(r.status == 0);
  CHECK(r.summary["requested_at_step"] == 1);
  CHECK(r.summary["final_state"] == "REQUESTED");
  CHECK(commands_after_first_request(r.record) == 0);
}

TEST_CASE("an acknowledged request hands the arm to the simulated surgeon, who finishes") {
  auto r = headless(
      "ack_surgeon",
      "scenario: config/scenarios/suboptimal_grasp.yaml\ntrial_seed: 3001\n"
      "surgeon: simulated\nacknowledge_after_s: 0.5\n"
      "meta_policy: {mode: either, position_threshold_mm2: -1000000, rotation_threshold_rad: -10}\n"
      "expect: {request: true, final_state: DONE}\n");
  INFO(r.out);
  CHECK(r.status == 0);
  bool teleop = false;
  for (const auto& h : r.summary["handover"]) teleop = teleop || h["to"] == "TELEOP";
  CHECK(teleop);
  CHECK(commands_after_first_request(r.record) == 0);
}

namespace {
// Trial 1001 with the completion check on (and `edits` to the random ensemble's config),
// the simulated surgeon answering any request.
Run completion_run(const std::string& name,
                   std::vector<std::pair<std::string, std::string>> edits) {
  edits.insert(edits.begin(), {"completion_check: false", "completion_check: true"});
  const std::string cfg =
      tg_test_support::random_ensemble_config(kRoot + "/" + name + "_config", 3, 7, edits);
  return headless(name,
                  "scenario: config/scenarios/default.yaml\ntrial_seed: 1001\n"
                  "surgeon: simulated\nacknowledge_after_s: 0.5\n"
                  "expect: {request: true, final_state: DONE}\n",
                  cfg);
}
}  // namespace

TEST_CASE("the completion check hands a stop on the rule to the surgeon, who finishes") {
  // Random members barely move, so the loop stops on the rule at t = 0 (termination 1 mm);
  // a completion threshold of 0 holds any spread to be too large there.
  auto r = completion_run("completion_surgeon",
                          {{"completion_threshold_mm2: 1.0", "completion_threshold_mm2: 0.0"}});
  INFO(r.out);
  CHECK(r.status == 0);
  CHECK(r.summary["requested_at_step"] == 0);
  CHECK(r.summary["var_final_p_mm2"].get<double>() > 0.0);
  bool reason = false;
  for (const auto& l : lines_of(r.record, "step"))
    reason = reason ||
             l["decision"]["reason"].get<std::string>().find("completion check: Var_p(0)") == 0;
  CHECK(reason);
  CHECK(commands_after_first_request(r.record) == 0);
}

TEST_CASE("the completion check hands a run that reaches the step limit to the surgeon") {
  // Termination 0: the random members never stop on the rule, so 2 steps run out; u(1)
  // out of reach, so that only the completion check can request.
  auto r = completion_run("step_limit_surgeon",
                          {{"position_threshold_mm2: -0.310", "position_threshold_mm2: 1000000"},
                           {"termination_mm: 1.0", "termination_mm: 0.0"},
                           {"max_steps: 20", "max_steps: 2"}});
  INFO(r.out);
  CHECK(r.status == 0);
  CHECK(r.summary["requested_at_step"] == 2);
  bool asked = false;
  for (const auto& l : lines_of(r.record, "transition"))
    asked = asked || (l["to"] == "REQUESTED" &&
                      l["reason"].get<std::string>().find("completion check: step limit 2") !=
                          std::string::npos);
  CHECK(asked);
}

namespace {
// A request forced at t = 1, nobody answering but the script's own events.
const std::string kForcedRequest =
    "scenario: config/scenarios/suboptimal_grasp.yaml\ntrial_seed: 3001\nsurgeon: "
    "scripted\nmax_ticks: 300\n"
    "meta_policy: {mode: either, position_threshold_mm2: -1000000, rotation_threshold_rad: -10}\n";

bool went_to_teleop(const std::vector<json>& record) {
  for (const auto& l : record)
    if (l["kind"] == "transition" && l["to"] == "TELEOP") return true;
  return false;
}

}  // namespace

TEST_CASE("a pedal tap after the request acknowledges it and hands the arm over") {
  auto r = headless("pedal_tap", kForcedRequest +
                                     "events:\n"
                                     "  - {at_state: REQUESTED, after_s: 0.1, action: pedal, "
                                     "pedal: acknowledge, pressed: true}\n"
                                     "  - {at_state: REQUESTED, after_s: 0.3, action: pedal, "
                                     "pedal: acknowledge, pressed: false}\n"
                                     "expect: {request: true}\n");
  INFO(r.out);
  CHECK(r.status == 0);
  REQUIRE(went_to_teleop(r.record));
  bool by_pedal = false;
  for (const auto& l : lines_of(r.record, "transition"))
    by_pedal = by_pedal || (l["to"] == "TELEOP" &&
                            l["reason"].get<std::string>().find("(pedal)") != std::string::npos);
  CHECK(by_pedal);
  const auto inputs = lines_of(r.record, "surgeon_input");
  REQUIRE(inputs.size() == 1);
  CHECK(inputs[0]["source"] == "pedal");
  CHECK(inputs[0]["accepted"] == true);
  CHECK(commands_after_first_request(r.record) == 0);
}

TEST_CASE("a pedal held down from before the request does not acknowledge it") {
  auto r = headless("pedal_held",
                    kForcedRequest +
                        "events:\n"
                        "  - {at_step: 0, action: pedal, pedal: acknowledge, pressed: true}\n"
                        "  - {at_state: REQUESTED, after_s: 0.3, action: pedal, pedal: "
                        "acknowledge, pressed: false}\n"
                        "expect: {request: true}\n");
  INFO(r.out);
  CHECK(r.status == 0);
  CHECK_FALSE(went_to_teleop(r.record));
  const auto inputs = lines_of(r.record, "surgeon_input");
  REQUIRE(inputs.size() == 1);
  CHECK(inputs[0]["accepted"] == false);
  CHECK(inputs[0]["reason"].get<std::string>().find("already down") != std::string::npos);
  CHECK(commands_after_first_request(r.record) == 0);
}

TEST_CASE("with presence required and the operator away, an acknowledgement hands nothing over") {
  const std::string cfg = tg_test_support::random_ensemble_config(
      kRoot + "_presence", 3, 7,
      {{"termination_mm: 1.0", "termination_mm: 0.0"},
       {"presence_required: false", "presence_required: true"}});
  auto away = headless("presence_away",
                       kForcedRequest +
                           "events:\n"
                           "  - {at_step: 0, action: presence, present: false}\n"
                           "  - {at_state: REQUESTED, after_s: 0.1, action: acknowledge}\n"
                           "  - {at_state: REQUESTED, after_s: 0.2, action: pedal, pedal: "
                           "acknowledge, pressed: true}\n"
                           "  - {at_state: REQUESTED, after_s: 0.3, action: pedal, pedal: "
                           "acknowledge, pressed: false}\n"
                           "expect: {request: true}\n",
                       cfg);
  INFO(away.out);
  CHECK(away.status == 0);
  CHECK_FALSE(went_to_teleop(away.record));
  const auto refused = lines_of(away.record, "surgeon_input");
  REQUIRE(refused.size() == 2);  // the key and the pedal, each refused with the reason
  for (const auto& l : refused) {
    CHECK(l["accepted"] == false);
    CHECK(l["reason"].get<std::string>().find("not at the console") != std::string::npos);
  }
  const auto presence = lines_of(away.record, "presence");
  REQUIRE(presence.size() == 1);
  CHECK(presence[0]["present"] == false);
  CHECK(commands_after_first_request(away.record) == 0);
  // The same with the operator present: the acknowledgement counts.
  auto present = headless("presence_here",
                          kForcedRequest +
                              "events:\n"
                              "  - {at_step: 0, action: presence, present: true}\n"
                              "  - {at_state: REQUESTED, after_s: 0.1, action: acknowledge}\n"
                              "expect: {request: true}\n",
                          cfg);
  INFO(present.out);
  CHECK(went_to_teleop(present.record));
}

TEST_CASE("a camera drop-out goes to HOLD within one step with the reason recorded") {
  auto r = headless("dropout",
                    "scenario: config/scenarios/default.yaml\ntrial_seed: 2002\nsurgeon: none\n"
                    "max_ticks: 20\nmeta_policy: {mode: both, position_threshold_mm2: 1000000, "
                    "rotation_threshold_rad: 10}\n"
                    "events:\n  - {at_step: 2, action: fault, fault: camera_dropout, value: 100}\n"
                    "expect: {final_state: HOLD, hold_reason_contains: camera}\n");
  INFO(r.out);
  CHECK(r.status == 0);
  CHECK(r.summary["steps"] == 2);  // nothing commanded after the drop-out
}

TEST_CASE("a loop allowed longer steps than the simulated arm takes is refused before it moves") {
  const std::string config = tg_test_support::random_ensemble_config(
      kRoot + "/long_steps_config", 2, 7,
      {{"max_translation_m: 0.010", "max_translation_m: 0.040"}});
  auto r = headless("long_steps",
                    "scenario: config/scenarios/default.yaml\ntrial_seed: 2001\nsurgeon: none\n"
                    "max_ticks: 4\n",
                    config);
  CHECK(r.status == 2);
  CHECK(r.out.find("servo.limits.max_translation_m: 0.04 exceeds the simulated arm's servo "
                   "step limit 0.03") != std::string::npos);
  CHECK(r.out.find("default.yaml") != std::string::npos);
  CHECK(r.record.empty());  // nothing ran, nothing was recorded as if it had
}

TEST_CASE(
    "a script switches the completion, progress and view checks and the slope check's steps, and "
    "the header says so") {
  auto r = headless("check_overrides",
                    "scenario: config/scenarios/default.yaml\ntrial_seed: 2001\nsurgeon: none\n"
                    "max_ticks: 3\nmeta_policy: {completion_check: true, completion_threshold_mm2: "
                    "2.5, progress_check: true, progress_min_ratio: 0.4, steps: none, view_check: "
                    "true, view_min_ratio: 0.3}\n");
  REQUIRE_FALSE(r.record.empty());
  const json& m = r.record.front()["meta_policy"];
  CHECK(m["steps"] == "none");
  CHECK(m["view_check"] == true);
  CHECK(m["view_min_ratio"] == doctest::Approx(0.3));
  CHECK(m["completion_check"] == true);
  CHECK(m["completion_threshold_mm2"] == doctest::Approx(2.5));
  CHECK(m["progress_check"] == true);
  CHECK(m["progress_min_ratio"] == doctest::Approx(0.4));
  auto bad =
      headless("check_overrides_bad",
               "scenario: config/scenarios/default.yaml\nmeta_policy: {progress_min_ratio: 99}\n");
  CHECK(bad.status == 2);
  CHECK(bad.out.find("meta_policy.progress_min_ratio") != std::string::npos);
  auto bad_steps =
      headless("check_overrides_bad_steps",
               "scenario: config/scenarios/default.yaml\nmeta_policy: {steps: often}\n");
  CHECK(bad_steps.status == 2);
  CHECK(bad_steps.out.find("meta_policy.steps") != std::string::npos);
}

TEST_CASE("the shipped configuration runs the shipped calibration, and the header names its file") {
  const std::string cfg = tg_test_support::random_ensemble_config(
      kRoot + "/calibrated-config", 3, 7,
      {{"thresholds_file: \"\"", "thresholds_file: config/thresholds.yaml"},
       {"termination_mm: 1.0", "termination_mm: 0.0"}});
  auto r = headless("calibrated",
                    "scenario: config/scenarios/default.yaml\ntrial_seed: 2001\nsurgeon: none\n"
                    "max_ticks: 2\n",
                    cfg);
  REQUIRE_FALSE(r.record.empty());
  const json& m = r.record.front()["meta_policy"];
  const std::string file = std::string(TG_SOURCE_DIR) + "/config/thresholds.yaml";
  CHECK(m["thresholds_file"] == file);
  tissueguard::MetaPolicyConfig shipped;
  tissueguard::config::apply_thresholds_file(file, shipped);
  CHECK(m["position_threshold_mm2"] == doctest::Approx(shipped.position_threshold_mm2));
  CHECK(m["completion_check"] == shipped.completion_check);
  CHECK(m["completion_threshold_mm2"] == doctest::Approx(shipped.completion_threshold_mm2));
  CHECK(m["steps"] == tissueguard::to_string(shipped.steps));  // what ran, from the file
  // The tests' own configuration keeps its listed values, and says it took no file.
  auto own = headless("uncalibrated",
                      "scenario: config/scenarios/default.yaml\ntrial_seed: 2001\nsurgeon: none\n"
                      "max_ticks: 2\n");
  REQUIRE_FALSE(own.record.empty());
  CHECK(own.record.front()["meta_policy"]["thresholds_file"] == "");
  CHECK(own.record.front()["meta_policy"]["position_threshold_mm2"] == doctest::Approx(-0.31));
}

TEST_CASE("a failed expectation exits with status 1 and a bad script with status 2") {
  auto fail = headless(
      "expect_fail",
      "scenario: config/scenarios/default.yaml\ntrial_seed: 2001\nsurgeon: none\nmax_ticks: 4\n"
      "meta_policy: {mode: both, position_threshold_mm2: 1000000, rotation_threshold_rad: 10}\n"
      "expect: {request: true}\n");
  CHECK(fail.status == 1);
  CHECK(fail.out.find("expectation failed: expected a request") != std::string::npos);
  auto bad = headless("bad_script", "scenario: config/scenarios/default.yaml\nsurgeon: maybe\n");
  CHECK(bad.status == 2);
  CHECK(bad.out.find("surgeon: 'maybe' is not one of") != std::string::npos);
}

TEST_CASE("a protocol block without a trial list, or with a group that is a path, is bad input") {
  auto no_goals =
      headless("protocol_no_goals",
               "scenario: config/scenarios/default.yaml\nprotocol: {phase: calibration}\n");
  CHECK(no_goals.status == 2);
  CHECK(no_goals.out.find("protocol: a protocol runs over a trial list") != std::string::npos);
  auto phase = headless("protocol_bad_phase",
                        "scenario: config/scenarios/default.yaml\ngoals: [g.pcd]\n"
                        "protocol: {phase: training}\n");
  CHECK(phase.status == 2);
  CHECK(phase.out.find("phase: 'training' is not one of") != std::string::npos);
  auto group = headless("protocol_bad_group",
                        "scenario: config/scenarios/default.yaml\ngoals: [g.pcd]\n"
                        "protocol: {phase: calibration, group: ../elsewhere}\n");
  CHECK(group.status == 2);
  CHECK(group.out.find("must be a plain name") != std::string::npos);
}

TEST_CASE("max_time_s ends a fast-mode episode on the simulator's clock, and the summary says so") {
  auto r = headless("max_time",
                    "scenario: config/scenarios/default.yaml\ntrial_seed: 2001\n"
                    "surgeon: none\nmax_ticks: 100000\nmax_time_s: 3\n"
                    "events:\n  - {at_step: 0, action: estop}\n");
  REQUIRE(r.summary.is_object());
  CHECK(r.summary["time_bounded"] == true);
  CHECK(r.summary["ticks_bounded"] == false);
  CHECK(r.summary["paced_hz"].is_null());  // fast mode runs its ticks back to back
  CHECK(r.summary["ticks"].get<int>() < 100000);
}

TEST_CASE(
    "averaged input draws and a step gain are on record and the arm moves the gain's share of "
    "p-hat") {
  const std::string config =
      tg_test_support::random_ensemble_config(kRoot + "/draws", 3, 7,
                                              {{"termination_mm: 1.0", "termination_mm: 0.0"},
                                               {"input_draws: 1 ", "input_draws: 3 "},
                                               {"step_gain: 1.0", "step_gain: 0.5"}});
  auto r = headless(
      "draws_gain",
      "scenario: config/scenarios/default.yaml\ntrial_seed: 2003\nsurgeon: none\nmax_ticks: 4\n"
      "meta_policy: {mode: both, position_threshold_mm2: 1000000, rotation_threshold_rad: 10}\n",
      config);
  INFO(r.out);
  REQUIRE(!r.record.empty());
  CHECK(r.record[0]["input_draws"] == 3);
  CHECK(r.record[0]["step_gain"] == 0.5);
  int moved = 0;
  for (const auto& l : r.record) {
    if (l["kind"] != "step" || l["command"]["kind"] != "servo") continue;
    const std::string note =
        l["command"]["note"];  // random members' rotations are clamped: that is fine
    if (note.find("translation") != std::string::npos ||
        note.find("workspace") != std::string::npos)
      continue;
    Eigen::Vector3d p_hat(l["p_hat_mm"][0].get<double>(), l["p_hat_mm"][1].get<double>(),
                          l["p_hat_mm"][2].get<double>());
    Eigen::Vector3d from(l["measured"]["position_m"][0].get<double>(),
                         l["measured"]["position_m"][1].get<double>(),
                         l["measured"]["position_m"][2].get<double>());
    Eigen::Vector3d to(l["command"]["goal"]["position_m"][0].get<double>(),
                       l["command"]["goal"]["position_m"][1].get<double>(),
                       l["command"]["goal"]["position_m"][2].get<double>());
    CHECK(((to - from) * 1e3 - 0.5 * p_hat).norm() < 1e-6);
    ++moved;
  }
  CHECK(moved >= 1);
}

TEST_CASE("replaying a recorded episode reproduces its decisions exactly") {
  auto rec = headless(
      "to_replay",
      "scenario: config/scenarios/default.yaml\ntrial_seed: 2003\nsurgeon: none\nmax_ticks: 6\n"
      "meta_policy: {mode: both, position_threshold_mm2: 1000000, rotation_threshold_rad: 10}\n");
  REQUIRE(rec.record.size() > 3);
  auto rep = headless("replayed", "backend: replay\nreplay: " + kRoot +
                                      "/to_replay\nsurgeon: none\nmax_ticks: 12\n"
                                      "meta_policy: {mode: both, position_threshold_mm2: 1000000, "
                                      "rotation_threshold_rad: 10}\n");
  INFO(rep.out);
  std::vector<json> a, b;
  for (const auto& l : rec.record)
    if (l["kind"] == "step") a.push_back(l);
  for (const auto& l : rep.record)
    if (l["kind"] == "step") b.push_back(l);
  REQUIRE(a.size() >= 2);
  REQUIRE(b.size() >= a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i]["members"] == b[i]["members"]);
    CHECK(a[i]["var_p_mm2"] == b[i]["var_p_mm2"]);
    CHECK(a[i]["decision"] == b[i]["decision"]);
    CHECK(a[i]["command"] == b[i]["command"]);
  }
}

TEST_CASE(
    "a replayed episode is judged on the recorded final view and measures the same distance") {
  const std::string cfg = tg_test_support::random_ensemble_config(
      kRoot + "/three_steps", 3, 7,
      {{"termination_mm: 1.0", "termination_mm: 0.0"}, {"max_steps: 20", "max_steps: 3"}});
  auto rec = headless(
      "to_replay_final",
      "scenario: config/scenarios/default.yaml\ntrial_seed: 2005\nsurgeon: none\nmax_ticks: 20\n" +
          kNeverRequest,
      cfg);
  INFO(rec.out);
  REQUIRE(rec.summary["final_state"] == "DONE");
  REQUIRE(rec.summary["final_distance_mm"].is_number());
  REQUIRE(rec.summary["final_frame_index"].is_number());
  // The sim's own measures beside the camera's: ground truth and the camera's floor.
  CHECK(rec.summary["final_node_distance_mm"].is_number());
  CHECK(rec.summary["camera_floor_mm"].get<double>() > 0);
  CHECK(rec.summary["final_distance_sampled_mm"].get<double>() >
        rec.summary["camera_floor_mm"].get<double>());
  auto rep = headless("replayed_final",
                      "backend: replay\nreplay: " + kRoot +
                          "/to_replay_final\nsurgeon: none\nmax_ticks: 20\n" + kNeverRequest,
                      cfg);
  INFO(rep.out);
  REQUIRE(rep.summary["final_state"] == "DONE");
  CHECK(rep.summary["final_distance_mm"] == rec.summary["final_distance_mm"]);
  CHECK(rep.summary["final_distance_sampled_mm"] == rec.summary["final_distance_sampled_mm"]);
  CHECK(rep.summary["success"] == rec.summary["success"]);
}

TEST_CASE("SIGTERM during a headless run holds the arm and ends with an interrupted summary") {
  const std::string dir = kRoot + "/interrupted";
  fs::remove_all(dir);
  const std::string script = kRoot + "/interrupted.yaml";
  // Asks at t = 1 and nobody answers: the run would wait in REQUESTED for a long time.
  std::ofstream(script)
      << "config: " << test_config()
      << "\nscenario: config/scenarios/default.yaml\nsurgeon: none\nmax_ticks: 1000000\n"
         "meta_policy: {mode: either, position_threshold_mm2: -1000000, rotation_threshold_rad: "
         "-10}\n";
  const std::string cmd =
      "( " + std::string(std::getenv("TG_BIN")) + " headless --script " + script + " --out " + dir +
      " >/dev/null 2>&1 & pid=$!; sleep 8; kill -TERM $pid; wait $pid; echo rc=$? )";
  const std::string out = tg_test_support::run_shell(cmd).output;
  INFO(out);
  CHECK(out.find("rc=143") != std::string::npos);  // 128 + SIGTERM, as a shell reports it
  REQUIRE(fs::exists(dir + "/summary.json"));
  const json s = json::parse(std::ifstream(dir + "/summary.json"));
  CHECK(s["interrupted"] == "SIGTERM");
  CHECK(s["final_state"] == "HOLD");
  CHECK(s["ticks_bounded"] == false);
  const auto record = tissueguard::io::read_episode_record(dir + "/episode.jsonl");
  REQUIRE(!record.empty());
  CHECK(record.back()["kind"] == "summary");
  CHECK(record.back()["summary"]["interrupted"] == "SIGTERM");
  bool held = false;
  for (const auto& l : record)
    if (l["kind"] == "transition" && l["to"] == "HOLD" && l["reason"] == "interrupted: SIGTERM")
      held = true;
  CHECK(held);
}

TEST_CASE(
    "capture: on the simulated backend writes the goal, returns the arm and runs the episode on "
    "the file") {
  auto r = headless("capture",
                    "scenario: config/scenarios/default.yaml\ntrial_seed: 2001\nsurgeon: none\n"
                    "capture: {teleop_s: 1, return: move}\nmax_ticks: 3\n");
  INFO(r.out);
  CHECK(r.status == 0);
  const std::string goal = kRoot + "/capture/goals/goal-001.pcd";
  CHECK(r.summary["captured_goal"] == goal);
  CHECK(fs::exists(goal));
  REQUIRE(!r.record.empty());
  CHECK(r.record.front()["goal_file"] == goal);
  // The simulated surgeon drove towards the scenario's goal: the captured grasp (the tool at
  // the capture) is away from the start, where the episode's first grasp is.
  std::ifstream in(goal, std::ios::binary);
  std::string grasp_line, start_line;
  for (std::string l; std::getline(in, l) && l.rfind("DATA", 0) != 0;) {
    if (l.rfind("# grasp_m:", 0) == 0) grasp_line = l;
    if (l.rfind("# start_pose:", 0) == 0) start_line = l;
  }
  CHECK(!grasp_line.empty());
  CHECK(!start_line.empty());
}

namespace {

// A copy of a recorded run with `edit` applied to its record's lines, and frames.bin cut to
// `frames_bytes` when that is given.
std::string tampered_copy(const std::string& from, const std::string& name,
                          const std::function<void(std::vector<json>&)>& edit,
                          std::optional<std::uintmax_t> frames_bytes = std::nullopt) {
  const std::string to = kRoot + "/" + name;
  fs::remove_all(to);
  fs::create_directories(to);
  fs::copy_file(from + "/frames.bin", to + "/frames.bin");
  if (frames_bytes) fs::resize_file(to + "/frames.bin", *frames_bytes);
  std::vector<json> lines = tissueguard::io::read_episode_record(from + "/episode.jsonl");
  edit(lines);
  std::ofstream out(to + "/episode.jsonl");
  for (const auto& l : lines) out << l.dump() << "\n";
  return to;
}

}  // namespace

TEST_CASE("a replay refuses a record whose steps, times, frames, poses or grasps cannot be true") {
  auto rec = headless("to_tamper",
                      "scenario: config/scenarios/default.yaml\ntrial_seed: 2007\nsurgeon: "
                      "none\nmax_ticks: 8\n" +
                          kNeverRequest);
  REQUIRE(lines_of(rec.record, "step").size() >= 3);
  const std::string src = kRoot + "/to_tamper";
  auto step_lines = [](std::vector<json>& lines) {
    std::vector<json*> out;
    for (auto& l : lines)
      if (l["kind"] == "step") out.push_back(&l);
    return out;
  };
  struct Case {
    std::string name, expect;
    std::function<void(std::vector<json>&)> edit;
  };
  const std::vector<Case> cases = {
      {"reversed", "(steps must increase)",
       [&](std::vector<json>& l) {
         auto s = step_lines(l);
         std::swap(*s[0], *s[2]);
       }},
      {"time_back", "than the step before it",
       [&](std::vector<json>& l) {
         auto s = step_lines(l);
         (*s[2])["time_s"] = (*s[1])["time_s"].get<double>() - 0.01;
       }},
      {"time_negative", "time_s is not a time",
       [&](std::vector<json>& l) { (*step_lines(l)[1])["time_s"] = -0.5; }},
      {"frame_out", "is not in frames.bin",
       [&](std::vector<json>& l) { (*step_lines(l)[1])["frame_index"] = 999; }},
      {"zero_quaternion", "quaternion is not unit",
       [&](std::vector<json>& l) {
         (*step_lines(l)[0])["measured"]["orientation_xyzw"] = {0, 0, 0, 0};
       }},
      {"five_quaternion", "quaternion is not unit",
       [&](std::vector<json>& l) {
         (*step_lines(l)[1])["measured"]["orientation_xyzw"] = {5, 0, 0, 0};
       }},
      {"far_grasp", "a grasp point is not finite or beyond",
       [&](std::vector<json>& l) { (*step_lines(l)[0])["grasps_m"][0][0] = 1e300; }},
      {"final_out", "final_frame: frame index",
       [&](std::vector<json>& l) {
         l.push_back({{"kind", "final_frame"}, {"frame_index", 4000}, {"time_s", 9.0}});
       }},
  };
  for (const auto& c : cases) {
    INFO(c.name);
    const std::string dir = tampered_copy(src, "tampered_" + c.name, c.edit);
    auto rep = headless("replay_" + c.name, "backend: replay\nreplay: " + dir +
                                                "\nsurgeon: none\nmax_ticks: 12\n" + kNeverRequest);
    CHECK(rep.status == 2);
    CHECK_MESSAGE(rep.out.find(dir + "/episode.jsonl:") != std::string::npos, rep.out);
    CHECK_MESSAGE(rep.out.find(c.expect) != std::string::npos, rep.out);
    CHECK(lines_of(rep.record, "step").empty());
  }
  // frames.bin cut inside the frames the steps read: refused, naming the torn tail.
  const auto bytes = fs::file_size(src + "/frames.bin");
  const std::string cut = tampered_copy(
      src, "tampered_cut", [](std::vector<json>&) {}, bytes / 3);
  auto rep = headless("replay_cut", "backend: replay\nreplay: " + cut +
                                        "\nsurgeon: none\nmax_ticks: 12\n" + kNeverRequest);
  CHECK(rep.status == 2);
  CHECK_MESSAGE(rep.out.find("torn tail of") != std::string::npos, rep.out);
}

TEST_CASE("a replay counts and reports the commands that differ from its record") {
  auto rec = headless("to_diverge",
                      "scenario: config/scenarios/default.yaml\ntrial_seed: 2009\nsurgeon: "
                      "none\nmax_ticks: 6\n" +
                          kNeverRequest);
  REQUIRE(lines_of(rec.record, "step").size() >= 2);
  auto same =
      headless("replay_same", "backend: replay\nreplay: " + kRoot +
                                  "/to_diverge\nsurgeon: none\nmax_ticks: 12\n" + kNeverRequest);
  REQUIRE(same.summary.contains("replay"));
  CHECK(same.summary["replay"]["divergences"] == 0);
  // Another step gain: every servo command differs from the recorded one.
  const std::string half_gain = tg_test_support::random_ensemble_config(
      kRoot + "/half_gain", 3, 7,
      {{"termination_mm: 1.0", "termination_mm: 0.0"}, {"step_gain: 1.0", "step_gain: 0.5"}});
  auto other = headless("replay_other",
                        "backend: replay\nreplay: " + kRoot +
                            "/to_diverge\nsurgeon: none\nmax_ticks: 12\n" + kNeverRequest,
                        half_gain);
  INFO(other.out);
  REQUIRE(other.summary.contains("replay"));
  CHECK(other.summary["replay"]["divergences"].get<int>() >= 1);
  CHECK(other.out.find("differ from the record") != std::string::npos);
}

TEST_CASE("a trial list with two goals of one file name is refused before anything runs") {
  const std::string dir = kRoot + "/same_name_goals";
  fs::remove_all(dir);
  for (const char* sub : {"/monday", "/tuesday"}) {
    fs::create_directories(dir + sub);
    std::ofstream(dir + sub + "/goal-001.pcd") << "not read: refused first\n";
  }
  auto r = headless("same_name_run", "scenario: config/scenarios/default.yaml\ngoals: [" + dir +
                                         "/monday, " + dir +
                                         "/tuesday]\n"
                                         "protocol: {phase: calibration, ready: none}\n");
  CHECK(r.status == 2);
  CHECK_MESSAGE(r.out.find("have one file name") != std::string::npos, r.out);
  CHECK(r.record.empty());
}

TEST_CASE("the record names its configuration, scenario, thresholds and ensemble by content") {
  const std::string th = kRoot + "/named_thresholds.yaml";
  std::ofstream(th) << "meta_policy: {mode: both, position_threshold_mm2: 1000000, "
                       "rotation_threshold_rad: 10}\n";
  auto r = headless("named_inputs",
                    "scenario: config/scenarios/default.yaml\ntrial_seed: 2011\n"
                    "surgeon: none\nmax_ticks: 2\nthresholds: " +
                        th + "\n");
  REQUIRE(!r.record.empty());
  const json& h = r.record.front();
  INFO(h.dump());
  CHECK(h["scenario"].get<std::string>().front() == '/');
  CHECK(h["meta_policy"]["thresholds_file"] == th);
  for (const char* k : {"config", "scenario", "thresholds"})
    CHECK(h["content_crc32"][k].get<std::string>().rfind("crc32 ", 0) == 0);
  CHECK(h["policy"].get<std::string>().find("(manifest crc32 ") != std::string::npos);
  // Another content under the same path is another identity.
  std::ofstream(th) << "meta_policy: {mode: either, position_threshold_mm2: 1000000, "
                       "rotation_threshold_rad: 10}\n";
  auto again = headless("named_inputs_again",
                        "scenario: config/scenarios/default.yaml\n"
                        "trial_seed: 2011\nsurgeon: none\nmax_ticks: 2\n"
                        "thresholds: " +
                            th + "\n");
  REQUIRE(!again.record.empty());
  CHECK(again.record.front()["content_crc32"]["thresholds"] != h["content_crc32"]["thresholds"]);
  CHECK(again.record.front()["content_crc32"]["scenario"] == h["content_crc32"]["scenario"]);
}
