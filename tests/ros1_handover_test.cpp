// The hand-over between autonomy and the dVRK console's teleoperation, both directions,
// against the fake dVRK's console (teleop/enable, select, following, the MTM's servo_cp).
#include <diagnostic_msgs/KeyValue.h>
#include <doctest/doctest.h>
#include <geometry_msgs/PoseStamped.h>
#include <std_msgs/Empty.h>
#include <std_msgs/String.h>

#include <algorithm>
#include <atomic>
#include <map>
#include <mutex>
#include <thread>

#include "test_support.h"
#include "tissueguard/core/error.h"

using namespace tissueguard;
using namespace tissueguard::hw;
using tg_test::drive;
using tg_test::graph;
using tg_test::run_capture;
using tg_test::wait_until;

namespace {

/// Who publishes on /PSM1/servo_cp: counts per publisher node, and what came while the
/// console's pair reported following.
struct ServoTap {
  explicit ServoTap(const std::string& arm) {
    ros::NodeHandle nh;
    sub = nh.subscribe<geometry_msgs::PoseStamped>(
        "/" + arm + "/servo_cp", 100,
        boost::function<void(const ros::MessageEvent<geometry_msgs::PoseStamped const>&)>(
            [this](const ros::MessageEvent<geometry_msgs::PoseStamped const>& e) {
              std::lock_guard<std::mutex> lock(mutex);
              ++by_publisher[e.getPublisherName()];
            }));
  }
  long from(const std::string& node) {
    std::lock_guard<std::mutex> lock(mutex);
    return by_publisher[node];
  }
  void reset() {
    std::lock_guard<std::mutex> lock(mutex);
    by_publisher.clear();
  }
  ros::Subscriber sub;
  std::mutex mutex;
  std::map<std::string, long> by_publisher;
};

/// The console topics our side publishes, as the console receives them.
struct ConsoleTap {
  ConsoleTap() {
    ros::NodeHandle nh;
    enable = nh.subscribe<std_msgs::Bool>("/console/teleop/enable", 10,
                                          [this](const std_msgs::Bool::ConstPtr& m) {
                                            std::lock_guard<std::mutex> lock(mutex);
                                            enables.push_back(m->data);
                                          });
    select = nh.subscribe<std_msgs::String>("/console/teleop/select", 10,
                                            [this](const std_msgs::String::ConstPtr& m) {
                                              std::lock_guard<std::mutex> lock(mutex);
                                              selected.push_back(m->data);
                                            });
    select_kv = nh.subscribe<diagnostic_msgs::KeyValue>(
        "/console/teleop/select_teleop_psm", 10, [this](const diagnostic_msgs::KeyValue::ConstPtr& m) {
          std::lock_guard<std::mutex> lock(mutex);
          selected.push_back(m->key + "->" + m->value);
        });
    hold = nh.subscribe<std_msgs::Empty>("/PSM1/hold", 10, [this](const std_msgs::Empty::ConstPtr&) {
      std::lock_guard<std::mutex> lock(mutex);
      ++holds;
    });
  }
  ros::Subscriber enable, select, select_kv, hold;
  std::mutex mutex;
  std::vector<bool> enables;
  std::vector<std::string> selected;
  int holds{0};
};

ArmCommand servo_to(const Pose& goal) {
  ArmCommand c;
  c.kind = CommandKind::kServo;
  c.goal = goal;
  return c;
}

/// Polls set_teleop like the supervisor does (read, set_teleop, write) until it returns
/// true or `timeout_s` passes.
bool hand(ros1::DvrkArm& arm, bool to_teleop, double timeout_s) {
  return wait_until([&] {
    arm.read();
    const bool done = arm.set_teleop(to_teleop);
    arm.write();
    return done;
  }, timeout_s);
}

}  // namespace

TEST_CASE("hand-over to the surgeon and back: hold, select, enable; disable, wait, resume") {
  graph().start_fake({"--start-enabled"});
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  ConsoleTap console;
  ServoTap servo("PSM1");
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();  // takes the arm: teleop/enable false, waits for following false
  CHECK(arm.handover() == ros1::Handover::kAutonomous);
  REQUIRE(wait_until([&] {
    std::lock_guard<std::mutex> lock(console.mutex);
    return !console.enables.empty();
  }, 3));
  {
    std::lock_guard<std::mutex> lock(console.mutex);
    CHECK(console.enables.back() == false);
  }
  const std::string us = ros::this_node::getName();
  arm.read();
  Pose goal = arm.state().measured;
  goal.position_m.x() += 0.001;
  drive(arm, 0.3, [&] { arm.command(servo_to(goal)); });
  CHECK(servo.from(us) > 0);

  // Hand to the surgeon.
  REQUIRE(hand(arm, true, 3));
  CHECK(arm.handover() == ros1::Handover::kTeleop);
  {
    std::lock_guard<std::mutex> lock(console.mutex);
    CHECK(console.holds >= 1);
    // teleop_select auto: both topics, so that any console release selects the pair.
    CHECK(std::count(console.selected.begin(), console.selected.end(), "MTMR->PSM1") == 1);
    CHECK(std::count(console.selected.begin(), console.selected.end(), "MTMR_PSM1") == 1);
    CHECK(console.enables.back() == true);
  }
  // The fake's MTM starts following 0.2 s after enable and streams its own servo_cp.
  REQUIRE(wait_until([&] { arm.read(); return arm.state().teleop_following; }, 3));
  CHECK(backend->teleop().following());
  CHECK(backend->teleop().describe().find("following") != std::string::npos);
  CHECK_FALSE(backend->teleop().next_goal(arm.state().measured, backend->now_s()).has_value());
  servo.reset();
  drive(arm, 0.5, [&] { arm.command(servo_to(goal)); });  // autonomy keeps trying: refused
  CHECK(servo.from(us) == 0);
  CHECK(servo.from("/fake_dvrk") > 20);  // the MTM's stream, ~100 per 0.5 s at 200 Hz
  CHECK(arm.state().error.find("hand-over phase is TELEOP") != std::string::npos);

  // Take the arm back.
  REQUIRE(hand(arm, false, 3));
  CHECK(arm.handover() == ros1::Handover::kAutonomous);
  arm.read();
  CHECK_FALSE(arm.state().teleop_following);
  {
    std::lock_guard<std::mutex> lock(console.mutex);
    CHECK(console.enables.back() == false);
  }
  servo.reset();
  goal = arm.state().measured;
  drive(arm, 0.3, [&] { arm.command(servo_to(goal)); });
  CHECK(servo.from(us) > 0);
  CHECK(servo.from("/fake_dvrk") == 0);
}

TEST_CASE("activation takes the arm from a console that is teleoperating it") {
  graph().start_fake({"--start-enabled", "--preselect", "MTMR_PSM1"});
  // An external client (the lab's script) enables teleop: the surgeon is driving.
  int rc = -1;
  run_capture("/usr/bin/rostopic pub -1 /console/teleop/enable std_msgs/Bool true", 20, &rc);
  CHECK(rc == 0);
  const std::string following = run_capture("/usr/bin/rostopic echo -n 1 /MTMR_PSM1/following", 20);
  CHECK(following.find("data: True") != std::string::npos);

  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  ServoTap servo("PSM1");
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();
  CHECK(arm.handover() == ros1::Handover::kAutonomous);
  arm.read();
  CHECK_FALSE(arm.state().teleop_following);
  const std::string after = run_capture("/usr/bin/rostopic echo -n 1 /MTMR_PSM1/following", 20);
  CHECK(after.find("data: False") != std::string::npos);
}

TEST_CASE(
    "the default settings select the pair on a 2.4 console that reads only "
    "/console/teleop/select") {
  graph().start_fake({"--start-enabled", "--teleop-select", "select"});
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());  // dvrk_version 2.2, auto
  ConsoleTap console;
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();
  REQUIRE(hand(arm, true, 3));
  REQUIRE(wait_until([&] { arm.read(); return arm.state().teleop_following; }, 3));
  std::lock_guard<std::mutex> lock(console.mutex);
  CHECK(std::count(console.selected.begin(), console.selected.end(), "MTMR_PSM1") == 1);
}

TEST_CASE(
    "the default settings select the pair on a 2.0-2.3 console that reads only select_teleop_psm") {
  graph().start_fake({"--start-enabled", "--teleop-select", "select_teleop_psm"});
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  ros1::DvrkArm& arm = tg_test::activate(*backend);
  REQUIRE(hand(arm, true, 3));
  CHECK(wait_until(
      [&] {
        arm.read();
        return arm.state().teleop_following;
      },
      3));
}

TEST_CASE(
    "teleop_select pinned to the other release's topic never selects: following stays false") {
  graph().start_fake({"--start-enabled", "--teleop-select", "select"});
  auto settings = tg_test::fake_settings();
  settings.teleop_select = "select_teleop_psm";  // wrong for a 2.4 console
  auto backend = ros1::make_ros1_backend(settings);
  ros1::DvrkArm& arm = tg_test::activate(*backend);
  REQUIRE(hand(arm, true, 3));  // the console confirms teleop enabled...
  drive(arm, 1.0, [] {});
  CHECK_FALSE(arm.state().teleop_following);  // ...but the pair was never selected
  CHECK_FALSE(backend->teleop().following());
}

TEST_CASE("a console that never confirms teleop enable holds the arm with the reason") {
  graph().start_fake({"--start-enabled"});
  auto settings = tg_test::fake_settings();
  settings.handover_timeout_s = 0.5;
  auto backend = ros1::make_ros1_backend(settings);
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();
  tg_test::Hook ack("teleop_ack");
  ack.set(false);
  const auto t0 = std::chrono::steady_clock::now();
  CHECK_FALSE(hand(arm, true, 1.5));
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CHECK(waited >= 1.4);  // hand() kept polling: set_teleop never returned true
  CHECK(arm.handover() == ros1::Handover::kHold);
  CHECK(arm.hold_reason().find("did not confirm /console/teleop/enabled true within 0.5 s") !=
        std::string::npos);
  arm.read();
  CHECK(arm.state().error.rfind("HOLD: ", 0) == 0);
  const long sent = arm.commands_sent();
  drive(arm, 0.2, [&] { arm.command(servo_to(arm.state().measured)); });
  CHECK(arm.commands_sent() == sent);
  ack.set(true);
}

TEST_CASE("a pair still following after teleop disable holds the arm, no servo_cp from us") {
  graph().start_fake({"--start-enabled"});
  auto settings = tg_test::fake_settings();
  settings.handover_timeout_s = 0.5;
  auto backend = ros1::make_ros1_backend(settings);
  ServoTap servo("PSM1");
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();
  REQUIRE(hand(arm, true, 3));
  REQUIRE(wait_until([&] { arm.read(); return arm.state().teleop_following; }, 3));
  tg_test::Hook stuck("stuck_following");
  stuck.set(true);
  CHECK_FALSE(hand(arm, false, 1.0));
  CHECK(arm.handover() == ros1::Handover::kHold);
  CHECK(arm.hold_reason().find("teleop MTMR_PSM1 still following 0.5 s after "
                               "/console/teleop/enable false") != std::string::npos);
  servo.reset();
  drive(arm, 0.3, [&] { arm.command(servo_to(arm.state().measured)); });
  CHECK(servo.from(ros::this_node::getName()) == 0);
  CHECK(servo.from("/fake_dvrk") > 0);
  // The operator frees the pair; clearing the hold while it still follows gives TELEOP.
  arm.clear_hold();
  CHECK(arm.handover() == ros1::Handover::kTeleop);
  stuck.set(false);
  REQUIRE(hand(arm, false, 3));
  CHECK(arm.handover() == ros1::Handover::kAutonomous);
}

TEST_CASE("bimanual: the second arm is only observed while the surgeon drives it") {
  graph().start_fake({"--start-enabled", "--arms", "PSM1,PSM2", "--pairs", "MTMR_PSM1,MTML_PSM2",
                      "--preselect", "MTML_PSM2"});
  auto settings = tg_test::fake_settings();
  settings.second_arm = "PSM2";
  settings.second_teleop_pair = "MTML_PSM2";
  run_capture("/usr/bin/rostopic pub -1 /console/teleop/enable std_msgs/Bool true", 20);
  auto backend = ros1::make_ros1_backend(settings);
  ServoTap servo1("PSM1");
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  REQUIRE(backend->second_arm() != nullptr);
  ros1::DvrkArm& psm2 = *backend->second_arm();
  psm2.configure();
  psm2.activate();
  arm.activate();  // bimanual: releases PSM1 by unselecting its pair, teleop stays on
  CHECK(arm.handover() == ros1::Handover::kAutonomous);
  REQUIRE(wait_until([&] { psm2.read(); return psm2.state().teleop_following; }, 3));
  // The surgeon's 2 mm-radius circle at pi rad/s moves PSM2 while PSM1 is autonomous: in
  // 0.4 s the tip moves along a chord of 2 * 2 mm * sin(0.2 pi) = 2.35 mm. An observed arm's
  // state() is current without read(): nobody ticks it.
  const Eigen::Vector3d p0 = psm2.state().measured.position_m;
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  CHECK((psm2.state().measured.position_m - p0).norm() > 0.001);
  CHECK(psm2.state().connected);
  arm.read();
  Pose goal = arm.state().measured;
  goal.position_m.y() += 0.001;
  drive(arm, 0.3, [&] { arm.command(servo_to(goal)); });
  CHECK(servo1.from(ros::this_node::getName()) > 0);
  CHECK_THROWS_AS(psm2.command(servo_to(goal)), HardwareError);
  CHECK_THROWS_AS(psm2.set_teleop(false), HardwareError);
  CHECK(psm2.set_teleop(true));
  const std::string enabled = run_capture("/usr/bin/rostopic echo -n 1 /console/teleop/enabled", 20);
  CHECK(enabled.find("data: True") != std::string::npos);
}

TEST_CASE("ros_namespace prefixes the arm, the pair and the console topics") {
  graph().start_fake({"--start-enabled", "--ns", "/dvrk"});
  auto settings = tg_test::fake_settings();
  settings.ros_namespace = "dvrk";
  auto backend = ros1::make_ros1_backend(settings);
  ServoTap servo("dvrk/PSM1");
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();
  CHECK(arm.handover() == ros1::Handover::kAutonomous);
  REQUIRE(hand(arm, true, 3));
  REQUIRE(wait_until([&] { arm.read(); return arm.state().teleop_following; }, 3));
  CHECK(backend->teleop().following());
  REQUIRE(wait_until([&] { return servo.from("/fake_dvrk") > 0; }, 3));
  REQUIRE(hand(arm, false, 3));
  const std::string state =
      run_capture("/usr/bin/rostopic echo -n 1 /dvrk/PSM1/operating_state", 20);
  CHECK(state.find("ENABLED") != std::string::npos);
}
