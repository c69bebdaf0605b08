// The paper's protocol over ROS, end to end, through the dvrk backend against the simulated
// world served on the dVRK's own topics (tissueguard-sim-dvrk): goals captured by
// teleoperation, the calibration phase, `calibrate`, the supervised phase with the simulated
// surgeon answering by pedal, `eval --report`, and a cross-check with the sim backend on the
// same worlds. Every step runs the real binary as a lab would, each in its own process.
#include "tissueguard/run/protocol.h"

#include <crtk_msgs/StringStamped.h>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <doctest/doctest.h>
#include <ros/ros.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Int64.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "binary_support.h"
#include "ros_graph.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/run/evaluation.h"

namespace fs = std::filesystem;
using namespace tg_test;
using namespace tg_test_support;

namespace {

// The worlds of this test: trial seeds no suite uses, one per captured goal.
const std::vector<long> kSeeds = {9301, 9302, 9303};

std::string seeds_flag() {
  std::string s;
  for (long k : kSeeds) s += (s.empty() ? "" : ",") + std::to_string(k);
  return s;
}

// One tissueguard command, bounded in time; its output is shown when it fails.
std::string tg(const std::string& args, int timeout_s, int expect_status = 0) {
  int status = -1;
  const std::string out = run_capture(binary() + " " + args, timeout_s, &status);
  INFO(args);
  INFO(out);
  CHECK(status == expect_status);
  return out;
}

// A headless script on the dvrk backend with `config`, no surgeon of its own (the node's
// answers by pedal), then `body`.
std::string dvrk_script(const std::string& config, int max_ticks, const std::string& body) {
  return "config: " + config +
         "\nbackend: dvrk\nsurgeon: none\nmax_ticks: " + std::to_string(max_ticks) + "\n" + body;
}

// A goal captured by teleoperation into goals_dir, the arm returning on move_cp.
std::string capture_script(const std::string& config, const std::string& goals_dir) {
  return dvrk_script(config, 1,
                     "capture: {teleop_s: 12, return: move, directory: " + goals_dir + "}\n");
}

// One phase of the protocol over the captured goals, the lab saying "ready" on its topic;
// `settings` go before the goals, `more` into the protocol's own map.
std::string phase_script(const std::string& config, const std::string& phase, int max_ticks,
                         const std::string& settings = "", const std::string& more = "") {
  return dvrk_script(config, max_ticks,
                     settings + "goals: [goals]\nprotocol: {phase: " + phase +
                         ", ready: topic, ready_timeout_s: 60" + more + "}\n");
}

// The simulated lab and world on the ROS graph, up until the test ends.
struct SimDvrk {
  Child node;
  explicit SimDvrk(const std::string& dir, const std::string& scenario = "default",
                   const std::string& seeds = seeds_flag(), bool start_enabled = false) {
    const std::string ready = dir + "/sim_dvrk_ready";
    std::vector<std::string> argv = {TG_SIM_DVRK,
                                     "--config",
                                     source_dir() + "/config/default.yaml",
                                     "--scenario",
                                     source_dir() + "/config/scenarios/" + scenario + ".yaml",
                                     "--seeds",
                                     seeds,
                                     "--answer-after",
                                     "0.5",
                                     "--ready-file",
                                     ready};
    if (start_enabled) argv.push_back("--start-enabled");
    node = Child(argv);
    REQUIRE(wait_until([&] { return fs::exists(ready); }, 60.0));
  }
};

}  // namespace

TEST_CASE(
    "the paper's protocol runs over ROS on a deforming simulated tissue: capture, calibration "
    "phase, calibrate, supervised phase answered by pedal, report, and the sim backend agrees") {
  graph();  // rosmaster on a free port; ROS_MASTER_URI for every child
  TempDir dir("protocol");
  SimDvrk sim(dir.str());
  int argc = 0;
  ros::init(argc, nullptr, "protocol_test", ros::init_options::AnonymousName);
  ros::NodeHandle nh;
  ros::Publisher lay_out = nh.advertise<std_msgs::Int64>("/sim_dvrk/lay_out", 1, true);
  const std::string config = source_dir() + "/config/sim_dvrk.yaml";
  // The lab powers and homes the PSM at the dVRK console; tissueguard never does.
  ros::Publisher state_command =
      nh.advertise<crtk_msgs::StringStamped>("/PSM1/state_command", 2, true);
  for (const char* command : {"enable", "home"}) {
    crtk_msgs::StringStamped c;
    c.string = command;
    state_command.publish(c);
    std::this_thread::sleep_for(std::chrono::seconds(1));
  }

  // 1. Capture one goal per world by teleoperation: the surgeon drives the tissue into its
  //    goal shape, the view is captured, the arm returns on move_cp.
  for (std::size_t k = 0; k < kSeeds.size(); ++k) {
    std_msgs::Int64 m;
    m.data = kSeeds[k];
    lay_out.publish(m);
    std::this_thread::sleep_for(std::chrono::seconds(2));  // the world laid out afresh
    const std::string script = dir / ("capture" + std::to_string(k + 1) + ".yaml");
    write_file(script, capture_script(config, dir.str() + "/goals"));
    tg("headless --script " + script + " --out " + dir / ("capture" + std::to_string(k + 1)), 120);
  }
  REQUIRE(fs::exists(dir / "goals/goal-003.pcd"));

  // The operator at the console: asked whether each calibration trial's shape is right, says
  // yes to the first two goals and no to the third (where the camera, on an in-distribution
  // goal, says yes: the two labels are kept side by side).
  ros::Publisher verdict = nh.advertise<std_msgs::Bool>("/tissueguard/protocol/verdict", 2);
  ros::Subscriber events = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/tissueguard/events", 20, [&verdict](const diagnostic_msgs::DiagnosticArray::ConstPtr& m) {
        for (const auto& s : m->status) {
          if (s.name != "tissueguard/protocol" || s.message.rfind("verdict:", 0) != 0) continue;
          std_msgs::Bool b;
          b.data = s.message.find("goal-003") == std::string::npos;
          std::thread([&verdict, b] {
            std::this_thread::sleep_for(std::chrono::milliseconds(300));
            verdict.publish(b);
          }).detach();
        }
      });
  ros::AsyncSpinner spinner(1);
  spinner.start();

  // 2. The calibration phase: the policy alone on each goal, the lab resetting the tissue.
  const std::string run = dir / "protocol";
  write_file(dir / "calibration.yaml", phase_script(config, "calibration", 100, "",
                                                    ", verdict: topic, verdict_timeout_s: 30"));
  tg("headless --script " + dir / "calibration.yaml" + " --out " + run, 300);
  std::vector<tissueguard::run::TrialResult> rows = tissueguard::run::read_trials(run);
  REQUIRE(rows.size() == kSeeds.size());
  for (const auto& r : rows) {
    CHECK(r.phase == "calibration");
    CHECK(r.calibration);
    CHECK(r.u1_position_mm2.has_value());  // the tissue moved and the members were read twice
    CHECK(r.var0_position_mm2.has_value());
    CHECK(!r.alone_node_distance_mm.has_value());  // no ground truth on a robot
    CHECK(r.label == "camera");
    REQUIRE(r.operator_success.has_value());
    CHECK(*r.operator_success == (r.goal_file.find("goal-003") == std::string::npos));
    CHECK(r.camera_success == r.alone_success);  // the camera decides; the operator beside it
  }
  // Run again: nothing is repeated or overwritten.
  const std::string before = read_file(run + "/trials.jsonl");
  const std::string again =
      tg("headless --script " + dir / "calibration.yaml" + " --out " + run, 60);
  CHECK(again.find("not repeated") != std::string::npos);
  CHECK(read_file(run + "/trials.jsonl") == before);

  // 3. calibrate on the robot's own trials.
  tg("calibrate --trials " + run + " --out " + dir / "thresholds.yaml", 30);
  REQUIRE(fs::exists(dir / "thresholds.yaml"));

  // 4. The supervised phase with the calibrated thresholds; the simulated surgeon at the
  //    console answers requests with the foot pedal (so the threshold requests at t = 1 here,
  //    to make sure the pedal path is exercised: every goal asks).
  write_file(dir / "supervised.yaml", phase_script(config, "supervised", 200,
                                                   "thresholds: thresholds.yaml\n"
                                                   "meta_policy: {position_threshold_mm2: -100000, "
                                                   "rotation_threshold_rad: -10}\n"));
  tg("headless --script " + dir / "supervised.yaml" + " --out " + run, 600);
  rows = tissueguard::run::read_trials(run);
  REQUIRE(rows.size() == 2 * kSeeds.size());
  int supervised = 0;
  for (const auto& r : rows) {
    if (r.phase != "supervised") continue;
    ++supervised;
    CHECK(r.requested);
    CHECK(r.requested_at_step == 1);
    CHECK(r.surgeon_success.has_value());  // the surgeon finished it after the pedal
    CHECK(r.u1_position_mm2.has_value());  // the label run's
    MESSAGE("supervised " << r.goal_file << ": request at step " << r.requested_at_step.value_or(-1)
                          << ", surgeon "
                          << std::string(r.surgeon_success.value_or(false) ? "succeeded" : "failed")
                          << " at " << r.surgeon_distance_mm.value_or(NAN) << " mm; label run "
                          << r.alone_distance_mm << " mm");
  }
  CHECK(supervised == static_cast<int>(kSeeds.size()));

  // 5. The report of the physical protocol, as for a suite.
  tg("eval --report " + run + " --docs " + dir / "docs", 60);
  const std::string report = read_file(dir / "docs/RESULTS.md");
  CHECK(report.find("Protocol trials on captured goals") != std::string::npos);
  CHECK(report.find("3 calibration trials") != std::string::npos);
  CHECK(report.find("the operator judged 3 label runs") != std::string::npos);

  // 6. The same worlds on the sim backend: the policy alone on the scenario's own goals.
  //    Over ROS the goal is a capture of the same shape (another noise draw) and the world
  //    runs in real time; outcomes must agree within the camera-noise floor.
  write_file(dir / "cross.yaml", "name: cross\nconfig: " + source_dir() +
                                     "/config/default.yaml\ngroups:\n" +
                                     "  - {name: sim, scenario: " + source_dir() +
                                     "/config/scenarios/default.yaml, trials: 3, first_seed: " +
                                     std::to_string(kSeeds.front()) + "}\n");
  tg("eval --suite " + dir / "cross.yaml" + " --out " + dir / "sim", 600);
  const std::vector<tissueguard::run::TrialResult> sim_rows =
      tissueguard::run::read_trials(dir / "sim");
  REQUIRE(sim_rows.size() == kSeeds.size());
  std::map<long, const tissueguard::run::TrialResult*> by_seed;
  for (const auto& r : sim_rows) by_seed[r.seed] = &r;
  // The shipped success threshold: an outcome within one camera floor of it is noise's to
  // decide, and only the distances are compared there.
  const double threshold_mm =
      tissueguard::config::load_app_config(source_dir() + "/config/default.yaml")
          .servo.success_chamfer_mm;
  int decisive = 0;
  for (const auto& r : rows) {
    if (r.phase != "calibration") continue;
    const tissueguard::run::TrialResult& s =
        *by_seed.at(kSeeds[static_cast<std::size_t>(r.seed - 1)]);
    INFO("goal " << r.goal_file << ": ROS " << r.alone_distance_mm << " mm in " << r.alone_steps
                 << " steps, sim " << s.alone_distance_mm << " mm in " << s.alone_steps);
    MESSAGE("cross-check seed " << s.seed << ": ROS " << r.alone_distance_mm << " mm, "
                                << r.alone_steps << " steps, u_p(1) "
                                << r.u1_position_mm2.value_or(NAN) << "; sim "
                                << s.alone_distance_mm << " mm, " << s.alone_steps
                                << " steps, u_p(1) " << s.u1_position_mm2.value_or(NAN)
                                << "; camera floor " << s.camera_floor_mm.value_or(NAN) << " mm");
    const double floor_mm = s.camera_floor_mm.value_or(0.6);
    if (std::abs(r.alone_distance_mm - threshold_mm) > floor_mm &&
        std::abs(s.alone_distance_mm - threshold_mm) > floor_mm) {
      ++decisive;
      CHECK(r.alone_success == s.alone_success);
    }
    CHECK(std::abs(r.alone_distance_mm - s.alone_distance_mm) <= 2.0 * floor_mm + 0.3);
  }
  CHECK(decisive >= 1);  // in-distribution goals: most end well inside the threshold
  ros::shutdown();
}

TEST_CASE("ready and verdicts count only from the inputs their mode names") {
  using K = tissueguard::hw::ConsoleInput::Kind;
  using tissueguard::run::says_ready;
  using tissueguard::run::verdict_of;
  const tissueguard::hw::ConsoleInput topic{K::kTissueReady, true, 0},
      press{K::kAcknowledgePedal, true, 0}, release{K::kAcknowledgePedal, false, 0},
      back{K::kHandBackPedal, true, 0}, no{K::kVerdict, false, 0};
  CHECK(says_ready(topic, "topic"));
  CHECK_FALSE(says_ready(press, "topic"));
  CHECK(says_ready(press, "pedal"));
  CHECK_FALSE(says_ready(release, "pedal"));
  CHECK_FALSE(says_ready(topic, "pedal"));
  CHECK(says_ready(topic, "any"));
  CHECK(says_ready(press, "any"));
  CHECK(verdict_of(no, "topic") == false);
  CHECK_FALSE(verdict_of(press, "topic").has_value());
  CHECK(verdict_of(press, "pedal") == true);
  CHECK(verdict_of(back, "pedal") == false);
  CHECK_FALSE(verdict_of(release, "pedal").has_value());
  CHECK_FALSE(verdict_of(no, "pedal").has_value());
  CHECK(verdict_of(no, "any") == false);
}

TEST_CASE(
    "over ROS the shipped meta-policy's view check hands a folding tissue to the surgeon by "
    "step 2, and the surgeon's pedal and teleoperation finish the trial") {
  graph();
  TempDir dir("protocol_view");
  // A fold (the grasp's far edge folded under): out of the networks' distribution, and in
  // 25 of 25 simulated folds the view closed under 0.53 of the path by t = 2, where the shipped
  // check asks at 0.597. The lab powers and homes the PSM: here the node starts so.
  SimDvrk sim(dir.str(), "fold", "9311", true);
  const std::string config = source_dir() + "/config/sim_dvrk.yaml";
  write_file(dir / "capture.yaml", capture_script(config, dir.str() + "/goals"));
  tg("headless --script " + dir / "capture.yaml" + " --out " + dir / "capture", 120);
  REQUIRE(fs::exists(dir / "goals/goal-001.pcd"));
  // The shipped configuration for the simulated dVRK, its calibrated thresholds unchanged.
  const std::string run = dir / "protocol";
  write_file(dir / "supervised.yaml", phase_script(config, "supervised", 200));
  tg("headless --script " + dir / "supervised.yaml" + " --out " + run, 300);
  const std::vector<tissueguard::run::TrialResult> rows = tissueguard::run::read_trials(run);
  REQUIRE(rows.size() == 1);
  const tissueguard::run::TrialResult& r = rows[0];
  INFO("request at step " << r.requested_at_step.value_or(-1) << ", view progress at t = 1 "
                          << r.view_progress1.value_or(NAN));
  CHECK(r.requested);
  REQUIRE(r.requested_at_step.has_value());
  CHECK(*r.requested_at_step <= 2);
  CHECK(r.surgeon_success.has_value());  // the pedal came, and the surgeon finished it
  // The supervised run's record says which check asked: the view check, once.
  int view_requests = 0;
  std::ifstream record(fs::path(r.run_dir) / "system" / "episode.jsonl");
  for (std::string line; std::getline(record, line);) {
    const nlohmann::json j = nlohmann::json::parse(line);
    if (j.value("kind", "") != "step" || !j.contains("decision")) continue;
    const nlohmann::json& d = j["decision"];
    if (d.value("request", false) && d.value("reason", std::string()).rfind("view check", 0) == 0)
      ++view_requests;
  }
  CHECK(view_requests == 1);
}
