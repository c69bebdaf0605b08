// The whole session (supervisor, record, screen snapshot) on the dVRK backend with the
// settings of config/dvrk.yaml, against the fake dVRK on a real ROS graph: a not-ready arm
// holds with the reason and nothing unsent is recorded; the screen's FOLLOWING is the
// console's own flag; the defaults run, hand over and hand back without a tracking fault.
#include <crtk_msgs/StringStamped.h>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <doctest/doctest.h>
#include <ros/ros.h>
#include <sensor_msgs/Joy.h>
#include <std_msgs/Float64MultiArray.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "ros_graph.h"
#include "tissueguard/cloud/cloud_file.h"
#include "tissueguard/cloud/goal_file.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/core/error.h"
#include "tissueguard/hw/ros1/dvrk_arm.h"
#include "tissueguard/loop/backend.h"
#include "tissueguard/loop/goal_capture.h"
#include "tissueguard/loop/session.h"
#include "tissueguard/run/evaluation.h"
#include "tissueguard/run/headless.h"
#include "tissueguard/run/open_session.h"

using namespace tissueguard;
using tg_test::graph;
using tg_test::wait_until;
using S = SupervisorState;

namespace {

/// Members spread by `spread(call)` mm around `action(call)` mm (base frame).
class ScriptedPolicy : public Policy {
 public:
  std::function<double(int)> spread = [](int call) { return 4.0 / (1 + call); };
  std::function<Eigen::Vector3d(int)> action = [](int) { return Eigen::Vector3d(3, 0, 0); };
  int calls{0};
  int points() const override { return 256; }
  int current_channels() const override { return 4; }
  int members() const override { return 3; }
  PolicyOutput predict(const NetworkInput&) override {
    const int call = calls++;
    const double s = spread(call);
    PolicyOutput out;
    for (int i = -1; i <= 1; ++i)
      out.members.push_back(
          {action(call) + Eigen::Vector3d(s * i, 0, 0), Eigen::Matrix3d::Identity()});
    return out;
  }
  std::string describe() const override { return "scripted"; }
};

/// The fake dVRK's scene in PSM1_base with config/dvrk.yaml's camera pose (25 cm above the
/// RCM, looking down): a table at z = -0.15 m and a 8 x 6 cm slab on it at z = -0.13 m.
std::string write_goal_cloud() {
  Eigen::Matrix3Xf pts(3, 64 * 48);
  int k = 0;
  for (int r = 0; r < 48; ++r) {
    for (int c = 0; c < 64; ++c) {
      const float x = 0.003f * static_cast<float>(c - 32), y = 0.003f * static_cast<float>(r - 24);
      const bool slab = std::abs(x) < 0.04f && std::abs(y) < 0.03f;
      pts.col(k++) = Eigen::Vector3f(x, -y, 0.25f - (slab ? 0.38f : 0.40f));
    }
  }
  const std::string path = "/tmp/tg_dvrk_session_test_goal.pcd";
  cloud::save_cloud_file(path, pts);
  return path;
}

struct Rig {
  ScriptedPolicy* policy{nullptr};
  hw::ros1::DvrkArm* arm{nullptr};
  std::unique_ptr<loop::Session> session;

  /// config/dvrk.yaml as shipped, pointed at the test's ROS master.
  explicit Rig(const std::string& name, std::function<void(ScriptedPolicy&)> setup = {},
               std::function<void(config::AppConfig&)> tune = {}) {
    config::AppConfig cfg =
        config::load_app_config(std::string(TG_SOURCE_DIR) + "/config/dvrk.yaml");
    cfg.ros.master_uri = graph().uri();
    cfg.ros.node_name = "tissueguard_session_test";
    cfg.ros.connect_timeout_s = 10.0;
    if (tune) tune(cfg);
    loop::BackendOptions bo;
    bo.goal_file = write_goal_cloud();
    bo.grasps_m = {Eigen::Vector3d(0, 0, -0.13)};
    loop::Backend be = run::make_backend(cfg, bo);
    arm = dynamic_cast<hw::ros1::DvrkArm*>(be.arm);
    REQUIRE(arm != nullptr);
    auto p = std::make_unique<ScriptedPolicy>();
    policy = p.get();
    if (setup) setup(*p);
    loop::SessionOptions so;
    so.run_dir = "/tmp/tg_dvrk_session_test_" + name;
    std::filesystem::remove_all(so.run_dir);
    so.backend = bo;
    so.keyboard_teleop = true;
    session = std::make_unique<loop::Session>(cfg.servo, std::move(be), std::move(p), so);
  }
  /// Ticks every `period_s` (as the session thread does at servo.rate_hz, slower than the
  /// camera) until `done` or `timeout_s`.
  bool tick_until(const std::function<bool()>& done, double timeout_s, double period_s = 0.1) {
    return wait_until(
        [&] {
          std::this_thread::sleep_for(std::chrono::duration<double>(period_s));
          session->tick();
          return done();
        },
        timeout_s);
  }
  void tick_for(double seconds) {
    tick_until([] { return false; }, seconds);
  }
  std::vector<nlohmann::json> record() const {
    std::vector<nlohmann::json> out;
    std::ifstream in(session->record_path());
    for (std::string line; std::getline(in, line);)
      if (!line.empty()) out.push_back(nlohmann::json::parse(line));
    return out;
  }
  /// Step lines whose command is a motion (servo or move).
  long motion_lines() const {
    long n = 0;
    for (const auto& j : record())
      if (j.contains("command") &&
          (j["command"]["kind"] == "servo" || j["command"]["kind"] == "move"))
        ++n;
    return n;
  }
  bool ever_held() const {
    for (const auto& j : record())
      if (j.value("kind", "") == "transition" && j.value("to", "") == "HOLD") return true;
    return false;
  }
};

void state_command(const std::string& cmd) {
  ros::NodeHandle nh;
  static ros::Publisher pub = nh.advertise<crtk_msgs::StringStamped>("/PSM1/state_command", 10);
  REQUIRE(wait_until([] { return pub.getNumSubscribers() > 0; }, 5));
  crtk_msgs::StringStamped m;
  m.header.stamp = ros::Time::now();
  m.string = cmd;
  pub.publish(m);
}

}  // namespace

TEST_CASE("a DISABLED, then unhomed arm holds with the reason and no unsent command is recorded") {
  graph().start_fake({});  // DISABLED and not homed, like a dVRK just started
  Rig r("not_ready");
  r.tick_for(1.0);
  CHECK(r.session->state() == S::kHold);
  CHECK(r.session->snapshot().state_reason.find(
            "arm not ready: DISABLED (enable it on the dVRK console)") != std::string::npos);
  CHECK(r.session->step() == 0);
  CHECK(r.motion_lines() == 0);
  CHECK(r.arm->commands_sent() == 0);
  CHECK_FALSE(r.session->snapshot().arm_moving);

  state_command("enable");
  REQUIRE(wait_until(
      [&] {
        r.arm->read();
        return r.arm->state().operating == hw::OperatingState::kEnabled;
      },
      5));
  r.session->resume();
  r.tick_for(0.5);
  CHECK(r.session->state() == S::kHold);
  CHECK(r.session->snapshot().state_reason.find("arm not ready: not homed") != std::string::npos);
  CHECK(r.motion_lines() == 0);

  state_command("home");
  REQUIRE(wait_until(
      [&] {
        r.arm->read();
        return r.arm->state().homed;
      },
      5));
  r.session->resume();
  REQUIRE(r.tick_until([&] { return r.session->step() >= 3; }, 10, 0.3));
  CHECK(r.session->state() == S::kAutonomous);
  // The record holds exactly the goals that went out.
  CHECK(r.motion_lines() == r.arm->commands_sent());
}

TEST_CASE("the screen's FOLLOWING is the console's following flag, not the hand-over phase") {
  // A 2.4 console that reads only teleop/select, with selection pinned to the 2.0-2.3 topic:
  // teleop is enabled but the pair is never selected, so the MTM never follows.
  graph().start_fake({"--start-enabled", "--teleop-select", "select"});
  {
    Rig r(
        "not_following", [](ScriptedPolicy& p) { p.spread = [](int call) { return 1.0 + call; }; },
        [](config::AppConfig& c) { c.ros.teleop_select = "select_teleop_psm"; });
    REQUIRE(r.tick_until([&] { return r.session->state() == S::kRequested; }, 10, 0.2));
    r.session->acknowledge();
    REQUIRE(r.tick_until([&] { return r.session->state() == S::kTeleop; }, 5));
    r.tick_for(1.0);
    CHECK(r.session->state() == S::kTeleop);
    CHECK_FALSE(r.arm->state().teleop_following);
    CHECK_FALSE(r.session->snapshot().teleop_following);
  }
  // The shipped teleop_select (auto) selects the pair on the same console: FOLLOWING shows.
  graph().start_fake({"--start-enabled", "--teleop-select", "select"});
  Rig r("following", [](ScriptedPolicy& p) { p.spread = [](int call) { return 1.0 + call; }; });
  REQUIRE(r.tick_until([&] { return r.session->state() == S::kRequested; }, 10, 0.2));
  r.session->acknowledge();
  CHECK(r.tick_until([&] { return r.session->snapshot().teleop_following; }, 5));
}

TEST_CASE(
    "config/dvrk.yaml runs 10 steps, a hand-over and a hand-back on a PSM with a 5 mm tracking "
    "limit, no fault") {
  graph().start_fake({"--start-enabled", "--tracking-limit", "0.005", "--teleop-select", "select"});
  Rig r("defaults", [](ScriptedPolicy& p) {
    // Rising spread at t = 1 (a request), falling after the hand-back (no request).
    p.spread = [](int call) { return call < 2 ? 1.0 + call : 4.0 / call; };
    // 10 mm steps (the loop's clamp) back and forth; 3 mm right after the hand-back.
    p.action = [](int call) {
      if (call == 2) return Eigen::Vector3d(3, 0, 0);
      return Eigen::Vector3d(call % 2 ? -10 : 10, 0, -1);
    };
  });
  REQUIRE(r.tick_until([&] { return r.session->state() == S::kRequested; }, 10, 0.3));
  CHECK(r.session->step() == 1);
  r.session->acknowledge();
  REQUIRE(r.tick_until([&] { return r.session->snapshot().teleop_following; }, 5));
  r.tick_for(0.5);  // the surgeon moves the arm a little
  r.session->hand_back();
  REQUIRE(r.tick_until([&] { return r.session->state() == S::kAutonomous; }, 5));
  REQUIRE(r.tick_until(
      [&] { return r.session->step() >= 11 || r.session->state() != S::kAutonomous; }, 20, 0.3));
  CHECK(r.session->step() == 11);
  CHECK(r.session->state() == S::kAutonomous);
  CHECK_FALSE(r.ever_held());
  r.arm->read();
  CHECK(r.arm->state().operating == hw::OperatingState::kEnabled);
  CHECK(r.arm->state().error.empty());
  // The 10 mm steps went on move_cp, the 3 mm one after the hand-back on servo_cp.
  CHECK(r.arm->moves_sent() == 10);
  CHECK(r.arm->commands_sent() == 11);
  CHECK(r.motion_lines() == 11);
}

namespace {
void send_joy(ros::Publisher& p, int value) {
  sensor_msgs::Joy j;
  j.header.stamp = ros::Time::now();
  j.buttons = {value};
  p.publish(j);
}
bool connected(ros::Publisher& p) {
  return wait_until([&] { return p.getNumSubscribers() > 0; }, 5);
}
}  // namespace

TEST_CASE("the dVRK foot pedal acknowledges a request; a pedal held from before does not") {
  graph().start_fake({"--start-enabled", "--teleop-select", "select"});
  ros::NodeHandle nh;
  ros::Publisher pedal = nh.advertise<sensor_msgs::Joy>("/footpedals/bicoag", 10);
  Rig r("pedal", [](ScriptedPolicy& p) { p.spread = [](int call) { return 1.0 + call; }; });
  REQUIRE(connected(pedal));
  send_joy(pedal, 1);  // the foot rests on the pedal before the question
  r.tick_for(0.3);
  REQUIRE(r.tick_until([&] { return r.session->state() == S::kRequested; }, 10, 0.2));
  send_joy(pedal, 0);
  r.tick_for(0.5);
  CHECK(r.session->state() == S::kRequested);  // that press was not an answer
  send_joy(pedal, 1);                          // a deliberate tap
  r.tick_for(0.2);
  send_joy(pedal, 0);
  CHECK(r.tick_until([&] { return r.session->state() == S::kTeleop; }, 5));
  int refused = 0, accepted = 0;
  for (const auto& j : r.record())
    if (j["kind"] == "surgeon_input") {
      ++(j["accepted"].get<bool>() ? accepted : refused);
      // Any node could publish the pedal's topic: the record names the one that did.
      CHECK(j["source"] == "pedal");
      CHECK(j["topic"] == "/footpedals/bicoag");
      CHECK(j["publisher"] == ros::this_node::getName());
    }
  CHECK(refused == 1);
  CHECK(accepted == 1);
}

TEST_CASE("with presence required, an absent operator's pedal hands nothing over") {
  graph().start_fake({"--start-enabled", "--teleop-select", "select"});
  ros::NodeHandle nh;
  ros::Publisher pedal = nh.advertise<sensor_msgs::Joy>("/footpedals/bicoag", 10);
  ros::Publisher present = nh.advertise<sensor_msgs::Joy>("/console/operator_present", 10, true);
  Rig r(
      "presence", [](ScriptedPolicy& p) { p.spread = [](int call) { return 1.0 + call; }; },
      [](config::AppConfig& c) { c.servo.surgeon.presence_required = true; });
  REQUIRE(connected(pedal));
  REQUIRE(connected(present));
  send_joy(present, 0);
  REQUIRE(r.tick_until([&] { return r.session->state() == S::kRequested; }, 10, 0.2));
  send_joy(pedal, 1);
  r.tick_for(0.2);
  send_joy(pedal, 0);
  r.tick_for(0.6);
  CHECK(r.session->state() == S::kRequested);
  CHECK(r.session->snapshot().operator_present == false);
  send_joy(present, 1);
  r.tick_for(0.3);
  send_joy(pedal, 1);
  r.tick_for(0.2);
  send_joy(pedal, 0);
  CHECK(r.tick_until([&] { return r.session->state() == S::kTeleop; }, 5));
  bool presence_recorded = false;
  for (const auto& j : r.record()) presence_recorded = presence_recorded || j["kind"] == "presence";
  CHECK(presence_recorded);
}

TEST_CASE("with presence required, an absent operator's hand-back pedal hands nothing back") {
  graph().start_fake({"--start-enabled", "--teleop-select", "select"});
  Rig r(
      "presence_hand_back",
      [](ScriptedPolicy& p) { p.spread = [](int call) { return 1.0 + call; }; },
      [](config::AppConfig& c) { c.servo.surgeon.presence_required = true; });
  ros::NodeHandle nh;  // after the backend started roscpp
  ros::Publisher ack = nh.advertise<sensor_msgs::Joy>("/footpedals/bicoag", 10);
  ros::Publisher back = nh.advertise<sensor_msgs::Joy>("/footpedals/cam_minus", 10);
  ros::Publisher present = nh.advertise<sensor_msgs::Joy>("/console/operator_present", 10, true);
  REQUIRE(connected(ack));
  REQUIRE(connected(back));
  REQUIRE(connected(present));
  send_joy(present, 1);
  REQUIRE(r.tick_until([&] { return r.session->state() == S::kRequested; }, 10, 0.2));
  send_joy(ack, 1);
  r.tick_for(0.2);
  send_joy(ack, 0);
  REQUIRE(r.tick_until([&] { return r.session->state() == S::kTeleop; }, 5));
  send_joy(present, 0);  // the surgeon leaves the console
  r.tick_for(0.3);
  send_joy(back, 1);
  r.tick_for(0.2);
  send_joy(back, 0);
  r.tick_for(0.6);
  CHECK(r.session->state() == S::kTeleop);
  bool refused = false;
  for (const auto& j : r.record())
    if (j["kind"] == "surgeon_input" && j["action"] == "hand_back") {
      CHECK(j["accepted"] == false);
      CHECK(j["reason"].get<std::string>().find("not at the console") != std::string::npos);
      CHECK(j["topic"] == "/footpedals/cam_minus");
      refused = true;
    }
  CHECK(refused);
  send_joy(present, 1);  // back at the console: the same gesture hands back
  r.tick_for(0.3);
  send_joy(back, 1);
  r.tick_for(0.2);
  send_joy(back, 0);
  CHECK(r.tick_until([&] { return r.session->state() == S::kAutonomous; }, 5));
}

TEST_CASE("the supervision topics carry the record's values; a script acknowledges on its topic") {
  graph().start_fake({"--start-enabled", "--teleop-select", "select"});
  ros::NodeHandle nh;
  std::mutex mu;
  std::vector<std::vector<double>> steps;
  std::vector<std::string> states;
  std::string layout;
  auto on_step = [&](const std_msgs::Float64MultiArray::ConstPtr& m) {
    std::lock_guard<std::mutex> lock(mu);
    steps.push_back(m->data);
    if (!m->layout.dim.empty()) layout = m->layout.dim[0].label;
  };
  auto on_state = [&](const diagnostic_msgs::DiagnosticArray::ConstPtr& m) {
    std::lock_guard<std::mutex> lock(mu);
    for (const auto& st : m->status) states.push_back(st.message);
  };
  ros::Subscriber su =
      nh.subscribe<std_msgs::Float64MultiArray>("/tissueguard/uncertainty", 100, on_step);
  ros::Subscriber ss =
      nh.subscribe<diagnostic_msgs::DiagnosticArray>("/tissueguard/state", 10, on_state);
  ros::Publisher ack = nh.advertise<sensor_msgs::Joy>("/tissueguard/acknowledge", 10);
  Rig r(
      "supervision", [](ScriptedPolicy& p) { p.spread = [](int call) { return 1.0 + call; }; },
      [](config::AppConfig& c) { c.ros.acknowledge_topic = true; });  // an acting topic: opt in
  REQUIRE(connected(ack));
  REQUIRE(wait_until([&] { return su.getNumPublishers() > 0 && ss.getNumPublishers() > 0; }, 5));
  REQUIRE(r.tick_until([&] { return r.session->state() == S::kRequested; }, 10, 0.2));
  send_joy(ack, 1);
  r.tick_for(0.2);
  send_joy(ack, 0);
  REQUIRE(r.tick_until([&] { return r.session->state() == S::kTeleop; }, 5));
  r.tick_for(0.3);
  // The record credits the script's topic and node, not the surgeon's pedal.
  int credited = 0;
  for (const auto& j : r.record())
    if (j["kind"] == "surgeon_input" && j["accepted"] == true) {
      CHECK(j["source"] == "topic");
      CHECK(j["topic"] == "/tissueguard/acknowledge");
      CHECK(j["publisher"] == ros::this_node::getName());
      ++credited;
    }
  CHECK(credited == 1);
  std::vector<nlohmann::json> record_steps;
  for (const auto& j : r.record())
    if (j["kind"] == "step") record_steps.push_back(j);
  std::lock_guard<std::mutex> lock(mu);
  CHECK(layout.find("var_p_mm2") != std::string::npos);
  REQUIRE(steps.size() == record_steps.size());
  REQUIRE(!steps.empty());
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const auto& d = steps[i];
    const auto& j = record_steps[i];
    REQUIRE(d.size() == 12);
    CHECK(d[2] == j["step"].get<double>());
    CHECK(d[3] == j["t"].get<double>());
    CHECK(d[4] == doctest::Approx(j["var_p_mm2"].get<double>()));
    CHECK(d[5] == doctest::Approx(j["var_r_rad"].get<double>()));
    if (j["u_p_mm2"].is_number()) {
      CHECK(d[6] == doctest::Approx(j["u_p_mm2"].get<double>()));
    } else {
      CHECK(std::isnan(d[6]));
    }
    CHECK((d[11] == 1.0) == j["decision"]["request"].get<bool>());
  }
  // The state topic followed the supervisor: started, asked, handed over.
  REQUIRE(states.size() >= 3);
  CHECK(states.front() == "AUTONOMOUS");
  CHECK(std::find(states.begin(), states.end(), "REQUESTED") != states.end());
  CHECK(states.back() == "TELEOP");
}

TEST_CASE(
    "a protocol answered on the ready topic is refused unless ros.acting_topics.protocol "
    "is on") {
  graph().start_fake({"--start-enabled"});
  const std::string dir = "/tmp/tg_dvrk_session_test_protocol_topic";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(write_goal_cloud(), dir + "/goal-001.pcd");
  std::ofstream(dir + "/script.yaml") << "config: " << TG_SOURCE_DIR << "/config/dvrk.yaml\n"
                                      << "backend: dvrk\ngoals: [goal-001.pcd]\n"
                                      << "surgeon: none\nmax_ticks: 1\n"
                                      << "protocol: {phase: calibration, ready: topic}\n";
  const run::HeadlessScript script = run::load_headless_script(dir + "/script.yaml");
  config::AppConfig cfg = config::load_app_config(std::string(TG_SOURCE_DIR) + "/config/dvrk.yaml");
  cfg.ros.master_uri = graph().uri();
  cfg.ros.connect_timeout_s = 10.0;
  // Any node on the master could say "ready" and start the arm: the lab must opt in.
  CHECK_THROWS_WITH_AS(run::run_headless(script, cfg, dir + "/out"),
                       doctest::Contains("needs ros.acting_topics.protocol: true"), ConfigError);
}

TEST_CASE("a headless script with backend dvrk, goal: and grasp: runs on the robot") {
  graph().start_fake({"--start-enabled"});
  const std::string dir = "/tmp/tg_dvrk_session_test_headless";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(write_goal_cloud(), dir + "/goal.pcd");
  std::ofstream(dir + "/script.yaml") << "config: " << TG_SOURCE_DIR << "/config/dvrk.yaml\n"
                                      << "backend: dvrk\ngoal: goal.pcd\ngrasp: [0, 0, -0.13]\n"
                                      << "surgeon: none\nmax_ticks: 1\n";
  const run::HeadlessScript script = run::load_headless_script(dir + "/script.yaml");
  config::AppConfig cfg = config::load_app_config(std::string(TG_SOURCE_DIR) + "/config/dvrk.yaml");
  cfg.ros.master_uri = graph().uri();
  cfg.ros.connect_timeout_s = 10.0;
  const run::HeadlessResult res = run::run_headless(script, cfg, dir + "/out");
  std::ifstream in(res.record_path);
  std::string first;
  REQUIRE(std::getline(in, first));
  CHECK(nlohmann::json::parse(first)["backend"] == "dvrk");
}

TEST_CASE(
    "a headless script on the dvrk backend ticks at servo.rate_hz, fires its time events on the "
    "session clock and stops at max_time_s") {
  graph().start_fake({"--start-enabled"});
  const std::string dir = "/tmp/tg_dvrk_session_test_paced";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(write_goal_cloud(), dir + "/goal.pcd");
  // 10 Hz for 2 s: about 20 ticks, however large max_ticks is; the estop at 1 s holds the arm.
  std::ofstream(dir + "/script.yaml")
      << "config: " << TG_SOURCE_DIR << "/config/dvrk.yaml\n"
      << "backend: dvrk\ngoal: goal.pcd\ngrasp: [0, 0, -0.13]\n"
      << "surgeon: scripted\nmax_ticks: 300000\nmax_time_s: 2.0\n"
      << "events:\n  - {at_time_s: 1.0, action: estop}\n";
  const run::HeadlessScript script = run::load_headless_script(dir + "/script.yaml");
  config::AppConfig cfg = config::load_app_config(std::string(TG_SOURCE_DIR) + "/config/dvrk.yaml");
  cfg.ros.master_uri = graph().uri();
  cfg.ros.connect_timeout_s = 10.0;
  cfg.servo.rate_hz = 10.0;
  const run::HeadlessResult res = run::run_headless(script, cfg, dir + "/out");
  CHECK(res.ticks >= 15);
  CHECK(res.ticks <= 22);
  CHECK(res.wall_s >= 1.9);
  const auto summary = nlohmann::json::parse(std::ifstream(dir + "/out/summary.json"));
  CHECK(summary["time_bounded"] == true);
  CHECK(summary["paced_hz"] == 10.0);
  // The estop fired about 1 s after the episode's start, on the session clock.
  const double t0 = summary["started_s"].get<double>();
  bool held = false;
  for (const auto& h : res.summary.handover)
    if (h.to == "HOLD") {
      held = true;
      CHECK(h.time_s - t0 >= 1.0);
      CHECK(h.time_s - t0 < 1.3);
    }
  CHECK(held);
}

TEST_CASE(
    "a goal captured on the fake dVRK is written, reloaded and starts an episode whose record "
    "names it") {
  graph().start_fake({"--start-enabled", "--teleop-select", "select"});
  const std::string dir = "/tmp/tg_dvrk_session_test_capture";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/script.yaml") << "config: " << TG_SOURCE_DIR << "/config/dvrk.yaml\n"
                                      << "backend: dvrk\ncapture: {teleop_s: 1.0, return: move}\n"
                                      << "surgeon: none\nmax_ticks: 3\n";
  const run::HeadlessScript script = run::load_headless_script(dir + "/script.yaml");
  config::AppConfig cfg = config::load_app_config(std::string(TG_SOURCE_DIR) + "/config/dvrk.yaml");
  cfg.ros.master_uri = graph().uri();
  cfg.ros.connect_timeout_s = 10.0;
  const run::HeadlessResult res = run::run_headless(script, cfg, dir + "/out");
  REQUIRE(res.captured_goal == dir + "/out/goals/goal-001.pcd");
  const cloud::GoalFile g = cloud::load_goal_file(res.captured_goal);
  CHECK(g.has_metadata);
  CHECK(g.preprocessed);
  CHECK(g.frame == "PSM1_base");
  CHECK(g.camera == cfg.ros.camera_topic);
  REQUIRE(g.start_pose.has_value());
  REQUIRE(g.grasps_m.size() == 1);
  // The surgeon's hand moved the tool (the fake console's 2 mm circle): the grasp is where
  // the tool was at the capture, not the start.
  CHECK((g.grasps_m[0] - g.start_pose->position_m).norm() > 0.0005);
  CHECK(g.points_m.cols() >= cfg.servo.cloud.min_valid_points);
  std::ifstream in(res.record_path);
  std::string first;
  REQUIRE(std::getline(in, first));
  const auto header = nlohmann::json::parse(first);
  CHECK(header["goal_file"] == res.captured_goal);
  CHECK_FALSE(header["goal_captured_at"].get<std::string>().empty());
  // The episode started at the start pose: its first step's grasp is the start's tool.
  bool stepped = false;
  for (std::string line; std::getline(in, line);) {
    const auto j = nlohmann::json::parse(line);
    if (j["kind"] != "step" || stepped) continue;
    stepped = true;
    const auto& gr = j["grasps_m"][0];
    const Eigen::Vector3d grasp(gr[0].get<double>(), gr[1].get<double>(), gr[2].get<double>());
    CHECK((grasp - g.start_pose->position_m).norm() < cfg.servo.capture.return_tolerance_m + 1e-6);
  }
  CHECK(stepped);
}

TEST_CASE(
    "a return to the start farther than servo.capture.max_return_m is refused and the arm stays "
    "the surgeon's") {
  graph().start_fake({"--start-enabled", "--teleop-select", "select"});
  config::AppConfig cfg = config::load_app_config(std::string(TG_SOURCE_DIR) + "/config/dvrk.yaml");
  cfg.ros.master_uri = graph().uri();
  cfg.ros.connect_timeout_s = 10.0;
  cfg.servo.capture.max_return_m = 0.0005;
  loop::BackendOptions bo;
  bo.capture_goal = true;
  loop::Backend be = run::make_backend(cfg, bo);
  const std::string dir = "/tmp/tg_dvrk_session_test_refused";
  std::filesystem::remove_all(dir);
  loop::GoalCapture cap(cfg.servo, be, dir, cfg.ros.camera_topic);
  cap.begin();
  REQUIRE(wait_until(
      [&] {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        cap.poll();
        return cap.snapshot().distance_to_start_m > 0.001;
      },
      5));
  CHECK_FALSE(cap.request_return());
  CHECK(cap.phase() == loop::SetupPhase::kSurgeon);
  CHECK(cap.snapshot().message.find("bring it back by teleoperation") != std::string::npos);
  auto* arm = dynamic_cast<hw::ros1::DvrkArm*>(be.arm);
  REQUIRE(arm != nullptr);
  CHECK(arm->moves_sent() == 0);
  // A capture still works, and a second one never replaces the first.
  const std::string a = cap.capture();
  const std::string b = cap.capture();
  CHECK(a != b);
  CHECK(std::filesystem::exists(a));
  CHECK(std::filesystem::exists(b));
}

TEST_CASE(
    "captured goals replay as a trial list: each trial starts at its goal's start pose and names "
    "its goal") {
  graph().start_fake({"--start-enabled", "--teleop-select", "select"});
  config::AppConfig cfg = config::load_app_config(std::string(TG_SOURCE_DIR) + "/config/dvrk.yaml");
  cfg.ros.master_uri = graph().uri();
  cfg.ros.connect_timeout_s = 10.0;
  const std::string dir = "/tmp/tg_dvrk_session_test_trials";
  std::filesystem::remove_all(dir);
  {
    loop::BackendOptions bo;
    bo.capture_goal = true;
    loop::Backend be = run::make_backend(cfg, bo);
    loop::GoalCapture cap(cfg.servo, be, dir + "/goals", cfg.ros.camera_topic);
    cap.begin();
    for (int k = 0; k < 2; ++k) {
      REQUIRE(wait_until(
          [&] {
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
            cap.poll();
            return cap.snapshot().distance_to_start_m > 0.001 &&
                   cap.snapshot().view_problem.empty();
          },
          5));
      cap.capture();
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
  }
  std::ofstream(dir + "/script.yaml")
      << "config: " << TG_SOURCE_DIR << "/config/dvrk.yaml\n"
      << "backend: dvrk\ngoals: [goals]\nsurgeon: none\nmax_ticks: 2\n"
      << "protocol: {phase: calibration, ready: none}\n";
  const run::HeadlessScript script = run::load_headless_script(dir + "/script.yaml");
  const run::HeadlessResult res = run::run_headless(script, cfg, dir + "/out");
  REQUIRE(res.trial_records.size() == 2);
  const std::vector<run::TrialResult> trials = run::read_trials(dir + "/out");
  REQUIRE(trials.size() == 2);
  for (int k = 0; k < 2; ++k) {
    const std::string goal = dir + "/goals/goal-00" + std::to_string(k + 1) + ".pcd";
    CHECK(trials[static_cast<std::size_t>(k)].goal_file == goal);
    CHECK(trials[static_cast<std::size_t>(k)].phase == "calibration");
    std::ifstream in(res.trial_records[static_cast<std::size_t>(k)]);
    std::string first;
    REQUIRE(std::getline(in, first));
    CHECK(nlohmann::json::parse(first)["goal_file"] == goal);
    const cloud::GoalFile g = cloud::load_goal_file(goal);
    for (std::string line; std::getline(in, line);) {
      const auto j = nlohmann::json::parse(line);
      if (j["kind"] != "step") continue;
      const auto& gr = j["grasps_m"][0];
      const Eigen::Vector3d grasp(gr[0].get<double>(), gr[1].get<double>(), gr[2].get<double>());
      CHECK((grasp - g.start_pose->position_m).norm() <
            cfg.servo.capture.return_tolerance_m + 1e-6);
      break;
    }
  }
}
