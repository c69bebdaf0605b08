// The dVRK arm over CRTK topics against the fake dVRK on a real ROS graph (own rosmaster).
#include <crtk_msgs/OperatingState.h>
#include <crtk_msgs/StringStamped.h>
#include <doctest/doctest.h>
#include <geometry_msgs/PoseStamped.h>
#include <sensor_msgs/Joy.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Empty.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <thread>

#include "test_support.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/config/schema.h"
#include "tissueguard/core/error.h"

using namespace tissueguard;
using namespace tissueguard::hw;
using tg_test::drive;
using tg_test::graph;
using tg_test::run_capture;
using tg_test::wait_until;

namespace {

ArmCommand servo_to(const Pose& goal) {
  ArmCommand c;
  c.kind = CommandKind::kServo;
  c.goal = goal;
  return c;
}

}  // namespace

TEST_CASE("the arm reads measured_cp and operating_state and servo_cp moves measured_cp") {
  graph().start_fake({"--start-enabled"});
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  // Camera frames come from the fake at 15 Hz; the interlock needs them.
  backend->camera().configure();
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.configure();
  arm.activate();
  arm.read();
  const ArmState s0 = arm.state();
  CHECK(s0.connected);
  CHECK(s0.operating == OperatingState::kEnabled);
  CHECK(s0.homed);
  // The fake starts its tip 12 cm down the PSM's -z axis.
  CHECK(s0.measured.position_m.z() == doctest::Approx(-0.12).epsilon(1e-6));
  CHECK(s0.stamp_s > 0.0);
  CHECK(std::abs(backend->now_s() - s0.stamp_s) < 0.2);

  // Walk +5 mm in x in 1 mm servo steps. The fake's controller is a first-order lag with
  // tau = 20 ms: after 0.5 s the residual is e^-25 of the last step, far below 0.1 mm.
  Pose goal = s0.measured;
  for (int i = 0; i < 5; ++i) {
    goal.position_m.x() += 0.001;
    arm.command(servo_to(goal));
    arm.write();
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  drive(arm, 0.5, [] {});
  const ArmState s1 = arm.state();
  CHECK(s1.measured.position_m.x() == doctest::Approx(0.005).epsilon(0.02));
  CHECK(arm.commands_sent() == 5);
  CHECK(arm.setpoint().position_m.x() == doctest::Approx(0.005).epsilon(1e-6));
  CHECK(s1.error.empty());
  arm.deactivate();
}

TEST_CASE("a goal outside the workspace box is refused and never reaches the robot") {
  graph().start_fake({"--start-enabled"});
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();
  arm.read();
  Pose goal = arm.state().measured;
  goal.position_m.x() += 0.2;  // 20 cm: outside the box (x within +-0.15 m)
  const CommandResult refused = arm.send(servo_to(goal));
  CHECK(refused.was_refused());
  CHECK(refused.reason.find("goal outside the workspace box") != std::string::npos);
  drive(arm, 0.3, [] {});
  CHECK(arm.commands_sent() == 0);
  CHECK(arm.state().error.find("servo not sent: goal outside the workspace box") !=
        std::string::npos);
  CHECK(arm.state().measured.position_m.x() == doctest::Approx(0.0).epsilon(1e-6));
  CHECK(arm.state().operating == OperatingState::kEnabled);

  Pose bad = goal;
  bad.position_m.x() = std::nan("");
  CHECK_THROWS_AS(arm.command(servo_to(bad)), HardwareError);
}

TEST_CASE("commands wait for ENABLED and homed, and rostopic pub drives state_command") {
  graph().start_fake({});  // starts DISABLED and not homed, like a powered-down dVRK
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();
  arm.read();
  CHECK(arm.state().operating == OperatingState::kDisabled);
  Pose goal = arm.state().measured;
  goal.position_m.y() += 0.002;
  arm.command(servo_to(goal));
  arm.write();
  arm.read();
  CHECK(arm.commands_sent() == 0);
  CHECK(arm.state().error.find("operating_state is DISABLED") != std::string::npos);

  // An external client enables and homes the arm: this only works when our generated
  // crtk_msgs/StringStamped has the dVRK's md5 sum (rostopic uses the genpy module).
  int rc = -1;
  run_capture("/usr/bin/rostopic pub -1 /PSM1/state_command crtk_msgs/StringStamped "
              "'{string: enable}'", 20, &rc);
  CHECK(rc == 0);
  REQUIRE(wait_until([&] { arm.read(); return arm.state().operating == OperatingState::kEnabled; }, 5));
  arm.command(servo_to(goal));
  arm.write();
  arm.read();
  CHECK(arm.commands_sent() == 0);
  CHECK(arm.state().error.find("not homed") != std::string::npos);
  arm.request_state("home");  // our own publisher this time; the fake homes in 0.3 s
  REQUIRE(wait_until([&] { arm.read(); return arm.state().homed; }, 5));
  drive(arm, 0.3, [&] { arm.command(servo_to(goal)); });
  CHECK(arm.commands_sent() > 0);
  CHECK(arm.state().measured.position_m.y() == doctest::Approx(0.002).epsilon(0.05));
  CHECK_THROWS_AS(arm.request_state("explode"), HardwareError);
}

TEST_CASE("rostopic echo sees operating_state and our servo_cp as documented") {
  graph().start_fake({"--start-enabled"});
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();
  const std::string state = run_capture("/usr/bin/rostopic echo -n 1 /PSM1/operating_state", 20);
  CHECK(state.find("state: \"ENABLED\"") != std::string::npos);
  CHECK(state.find("is_homed: True") != std::string::npos);

  // Stream servo_cp at 100 Hz while an external echo listens for one message.
  std::string echoed;
  std::thread echo([&] { echoed = run_capture("/usr/bin/rostopic echo -n 1 /PSM1/servo_cp", 20); });
  arm.read();
  Pose goal = arm.state().measured;
  goal.position_m.x() = 0.003;  // 3 mm: one step within max_step_m (4 mm)
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (echoed.empty() && std::chrono::steady_clock::now() < end) {
    drive(arm, 0.1, [&] { arm.command(servo_to(goal)); });
  }
  echo.join();
  CHECK(echoed.find("x: 0.003") != std::string::npos);
  CHECK(echoed.find("z: -0.12") != std::string::npos);
  CHECK(echoed.find("frame_id: \"PSM1_base\"") != std::string::npos);
}

TEST_CASE("measured_cp with a zero header stamp is ignored and the arm counts as lost") {
  graph().start_fake({"--start-enabled"});
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();
  arm.read();
  const Pose before = arm.state().measured;
  tg_test::Hook zero("arm_zero_stamp");
  zero.set(true);  // the fake now sends (9, 9, 9) m with stamp 0
  drive(arm, 0.5, [] {});  // longer than arm_timeout_s 0.3 s
  CHECK(arm.zero_stamps_ignored() > 10);  // 200 Hz for ~0.5 s, two topics
  CHECK(arm.state().measured.position_m.x() == doctest::Approx(before.position_m.x()));
  CHECK(arm.state().measured.position_m.x() < 1.0);
  CHECK_FALSE(arm.state().connected);
  Pose goal = before;
  goal.position_m.x() += 0.001;
  arm.command(servo_to(goal));
  arm.write();
  arm.read();
  CHECK(arm.commands_sent() == 0);
  CHECK(arm.state().error.find("measured_cp older than") != std::string::npos);
  zero.set(false);
  REQUIRE(wait_until([&] { arm.read(); return arm.state().connected; }, 3));
  CHECK(arm.state().measured.position_m.x() == doctest::Approx(before.position_m.x()).epsilon(1e-6));
}

TEST_CASE("an impossible move_cp faults the robot and the backend reports FAULT with its text") {
  graph().start_fake({"--start-enabled"});
  auto settings = tg_test::fake_settings();
  settings.command_topic = "move_cp";
  settings.workspace_min_m = {-1.0, -1.0, -1.0};  // our own box lets it through on purpose
  settings.workspace_max_m = {1.0, 1.0, 1.0};
  auto backend = ros1::make_ros1_backend(settings);
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();
  arm.read();
  // A reachable move first: 3 cm at the fake's 5 cm/s takes 0.6 s and reports busy.
  Pose goal = arm.state().measured;
  goal.position_m.y() = 0.03;
  ArmCommand move;
  move.kind = CommandKind::kMove;
  move.goal = goal;
  arm.command(move);
  arm.write();
  REQUIRE(wait_until([&] { arm.read(); return arm.state().busy; }, 2));
  CHECK(arm.state().at_rest_since_s == 0.0);  // a running move is motion
  REQUIRE(wait_until([&] { arm.read(); return !arm.state().busy; }, 3));
  drive(arm, 0.2, [] {});
  CHECK(arm.state().measured.position_m.y() == doctest::Approx(0.03).epsilon(0.01));
  // At rest since the move ended, on measured_cp's clock.
  CHECK(arm.state().at_rest_since_s > 0.0);
  CHECK(arm.state().at_rest_since_s <= arm.state().stamp_s - 0.15);

  move.goal.position_m = Eigen::Vector3d(0.5, 0.0, -0.12);  // 0.51 m from the RCM
  arm.command(move);
  arm.write();
  REQUIRE(wait_until([&] { arm.read(); return arm.state().operating == OperatingState::kFault; }, 3));
  drive(arm, 0.1, [] {});
  CHECK(arm.state().error.find("outside the reachable workspace") != std::string::npos);
  const long sent = arm.commands_sent();
  arm.command(move);
  arm.write();
  CHECK(arm.commands_sent() == sent);
}

TEST_CASE("the legacy dVRK 2.1 option talks TransformStamped and lower-case states") {
  graph().start_fake({"--start-enabled", "--legacy"});
  auto settings = tg_test::fake_settings();
  settings.dvrk_version = "2.1";
  auto backend = ros1::make_ros1_backend(settings);
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();
  arm.read();
  CHECK(arm.state().connected);
  CHECK(arm.state().operating == OperatingState::kEnabled);  // sent as "enabled"
  const std::string echoed = run_capture("/usr/bin/rostopic echo -n 1 /PSM1/operating_state", 20);
  CHECK(echoed.find("state: \"enabled\"") != std::string::npos);
  Pose goal = arm.state().measured;
  goal.position_m.z() = -0.115;  // 5 mm up
  drive(arm, 0.5, [&] { arm.command(servo_to(goal)); });
  CHECK(arm.state().measured.position_m.z() == doctest::Approx(-0.115).epsilon(1e-3));
  const std::string type = run_capture("/usr/bin/rostopic type /PSM1/servo_cp", 20);
  CHECK(type.find("geometry_msgs/TransformStamped") != std::string::npos);
}

TEST_CASE("a PoseStamped client cannot talk to a 2.1 dVRK: the md5 check keeps them apart") {
  graph().start_fake({"--start-enabled", "--legacy"});
  auto settings = tg_test::fake_settings();
  settings.dvrk_version = "2.2";
  settings.connect_timeout_s = 1.0;
  auto backend = ros1::make_ros1_backend(settings);
  CHECK_THROWS_AS(backend->arm().activate(), HardwareError);
}

TEST_CASE("record_bag writes what was commanded and measured") {
  graph().start_fake({"--start-enabled"});
  auto settings = tg_test::fake_settings();
  settings.record_bag = true;
  settings.bag_path = graph().dir() + "/arm.bag";
  {
    auto backend = ros1::make_ros1_backend(settings);
    backend->camera().activate();
    ros1::DvrkArm& arm = backend->arm();
    arm.activate();
    arm.read();
    Pose goal = arm.state().measured;
    goal.position_m.x() = 0.002;
    drive(arm, 0.5, [&] { arm.command(servo_to(goal)); });
  }
  const std::string info = run_capture(
      "/usr/bin/python3 -c \"import rosbag; b = rosbag.Bag('" + settings.bag_path +
          "'); t = b.get_type_and_topic_info().topics; "
          "print(' '.join(k + '=' + str(v.message_count) for k, v in sorted(t.items())))\"",
      30);
  INFO(info);
  // ~50 servo ticks in 0.5 s and the 200 Hz measured_cp stream over the whole test.
  CHECK(info.find("/PSM1/servo_cp=") != std::string::npos);
  CHECK(info.find("/PSM1/measured_cp=") != std::string::npos);
  CHECK(info.find("/PSM1/operating_state=") != std::string::npos);
  CHECK(info.find("/console/teleop/enable=1") != std::string::npos);
}

TEST_CASE("the generated crtk_msgs carry the upstream md5 sums") {
  // Computed with gencpp from collaborative-robotics/crtk_msgs' own OperatingState.msg and
  // StringStamped.msg (release 1.3.0); a changed field would change them and the dVRK's
  // publishers would drop our connections.
  CHECK(std::string(ros::message_traits::MD5Sum<crtk_msgs::OperatingState>::value()) ==
        "b1bd4021639d9d9c5fbfff78d6ff3158");
  CHECK(std::string(ros::message_traits::MD5Sum<crtk_msgs::StringStamped>::value()) ==
        "5e3e46086181199270f1ac3a28a5977f");
  CHECK(std::string(ros::message_traits::DataType<crtk_msgs::OperatingState>::value()) ==
        "crtk_msgs/OperatingState");
}

TEST_CASE("the ros: section rejects bad extrinsics, names and unknown keys with the key path") {
  auto parse = [](const std::string& yaml) {
    hw::RosSettings s;
    config::Section sec(YAML::Load(yaml), "test.yaml", "ros");
    config::bind(sec, s);
    return s;
  };
  const auto ok = parse("arm: PSM2\nbase_from_camera: [0.1, 0, 0.4, 0, 0, 0, 1]\n"
                        "teleop_select: select\nmax_frame_age_s: 0.2\n");
  CHECK(ok.arm == "PSM2");
  CHECK(ok.base_from_camera[0] == doctest::Approx(0.1));
  CHECK(ok.teleop_select == "select");
  CHECK(ok.max_frame_age_s == doctest::Approx(0.2));
  // |(0, 0, 0.5, 0.5)| = 0.707: not a rotation.
  CHECK_THROWS_WITH_AS(parse("base_from_camera: [0, 0, 0.4, 0, 0, 0.5, 0.5]\n"),
                       doctest::Contains("base_from_camera"), ConfigError);
  CHECK_THROWS_WITH_AS(parse("arm: 'PSM 1'\n"), doctest::Contains("not a valid ROS name"),
                       ConfigError);
  CHECK_THROWS_WITH_AS(parse("second_arm: PSM1\n"), doctest::Contains("must differ"), ConfigError);
  for (const char* key : {"pedal_acknowledge_topic", "pedal_hand_back_topic", "operator_present_topic",
                          "supervision_namespace"}) {
    INFO(key);
    CHECK_THROWS_WITH_AS(parse(std::string(key) + ": '/foot pedal'\n"), doctest::Contains(key), ConfigError);
    CHECK(parse(std::string(key) + ": ''\n").arm == "PSM1");  // empty: not used
  }
  CHECK_THROWS_WITH_AS(parse("master_uri: 127.0.0.1:11311\n"), doctest::Contains("http://"),
                       ConfigError);
  CHECK_THROWS_WITH_AS(parse("workspace_min_m: [0, 0, 0]\nworkspace_max_m: [0.1, 0.1, 0]\n"),
                       doctest::Contains("workspace_max_m"), ConfigError);
  CHECK_THROWS_WITH_AS(parse("camera_topc: /x\n"), doctest::Contains("camera_topc"), ConfigError);
  CHECK(parse("rest_band_m: 0.0002\n").rest_band_m == doctest::Approx(0.0002));
  CHECK_THROWS_WITH_AS(parse("rest_band_m: 0\n"), doctest::Contains("rest_band_m"), ConfigError);
  CHECK_THROWS_WITH_AS(parse("rest_band_rad: .nan\n"), doctest::Contains("rest_band_rad"),
                       ConfigError);
}

TEST_CASE(
    "the acting topics are off unless ros.acting_topics turns each on, and the publishers "
    "believed are names or prefixes") {
  auto parse = [](const std::string& yaml) {
    hw::RosSettings s;
    config::Section sec(YAML::Load(yaml), "test.yaml", "ros");
    config::bind(sec, s);
    return s;
  };
  const auto none = parse("arm: PSM1\n");
  CHECK_FALSE(none.acknowledge_topic);
  CHECK_FALSE(none.hand_back_topic);
  CHECK_FALSE(none.protocol_topics);
  CHECK(none.arm_publisher.empty());
  CHECK(none.console_publisher.empty());
  const auto on = parse(
      "acting_topics: {acknowledge: true, protocol: true}\n"
      "arm_publisher: /dvrk_*\nconsole_publisher: /dvrk_console\n");
  CHECK(on.acknowledge_topic);
  CHECK_FALSE(on.hand_back_topic);
  CHECK(on.protocol_topics);
  CHECK(on.arm_publisher == "/dvrk_*");
  CHECK_THROWS_WITH_AS(parse("acting_topics: {ack: true}\n"),
                       doctest::Contains("ros.acting_topics.ack"), ConfigError);
  CHECK_THROWS_WITH_AS(parse("acting_topics: {hand_back: true}\nsupervision_namespace: ''\n"),
                       doctest::Contains("supervision_namespace"), ConfigError);
  CHECK_THROWS_WITH_AS(parse("arm_publisher: '*'\n"), doctest::Contains("matches every node"),
                       ConfigError);
  CHECK_THROWS_WITH_AS(parse("console_publisher: '/dv rk'\n"),
                       doctest::Contains("console_publisher"), ConfigError);
  // The shipped configurations leave the acting topics off; only the simulated lab's opts in.
  for (const char* file : {"default.yaml", "dvrk.yaml"}) {
    INFO(file);
    const auto c = config::load_app_config(std::string(TG_SOURCE_DIR) + "/config/" + file);
    CHECK_FALSE(c.ros.acknowledge_topic);
    CHECK_FALSE(c.ros.hand_back_topic);
    CHECK_FALSE(c.ros.protocol_topics);
  }
}

namespace {

/// Everything the backend's console inputs received within `seconds`.
std::vector<ConsoleInput> collect(ros1::Ros1Backend& backend, double seconds) {
  std::vector<ConsoleInput> out;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    for (auto& c : backend.console_inputs().drain()) out.push_back(c);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return out;
}

}  // namespace

TEST_CASE("the acting topics are not subscribed by default; turned on, they say who published") {
  graph().start_fake({"--start-enabled"});
  auto plain = ros1::make_ros1_backend(tg_test::fake_settings());  // roscpp starts here
  ros::NodeHandle nh;
  ros::Publisher ack = nh.advertise<sensor_msgs::Joy>("/tissueguard/acknowledge", 10);
  ros::Publisher back = nh.advertise<sensor_msgs::Joy>("/tissueguard/hand_back", 10);
  ros::Publisher ready = nh.advertise<std_msgs::Empty>("/tissueguard/protocol/ready", 10);
  ros::Publisher verdict = nh.advertise<std_msgs::Bool>("/tissueguard/protocol/verdict", 10);
  auto send_all = [&] {
    sensor_msgs::Joy j;
    j.buttons = {1};
    ack.publish(j);
    back.publish(j);
    ready.publish(std_msgs::Empty());
    std_msgs::Bool b;
    b.data = true;
    verdict.publish(b);
  };
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  for (auto* p : {&ack, &back, &ready, &verdict}) {
    INFO(p->getTopic());
    CHECK(p->getNumSubscribers() == 0);
  }
  send_all();
  CHECK(collect(*plain, 0.5).empty());
  plain.reset();
  auto settings = tg_test::fake_settings();
  settings.acknowledge_topic = true;
  settings.hand_back_topic = true;
  settings.protocol_topics = true;
  auto backend = ros1::make_ros1_backend(settings);
  REQUIRE(wait_until(
      [&] {
        return ack.getNumSubscribers() > 0 && back.getNumSubscribers() > 0 &&
               ready.getNumSubscribers() > 0 && verdict.getNumSubscribers() > 0;
      },
      5));
  send_all();
  const auto got = collect(*backend, 0.5);
  REQUIRE(got.size() == 4);
  for (const auto& c : got) {
    INFO(c.topic);
    CHECK(c.source == "topic");
    CHECK(c.topic.rfind("/tissueguard/", 0) == 0);
    CHECK(c.publisher == ros::this_node::getName());
  }
}

TEST_CASE("a pedal's topic believes one node: a second node's presses are refused") {
  graph().start_fake({"--start-enabled"});
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  ros::NodeHandle nh;
  ros::Publisher pedal = nh.advertise<sensor_msgs::Joy>("/footpedals/bicoag", 10);
  REQUIRE(wait_until([&] { return pedal.getNumSubscribers() > 0; }, 5));
  sensor_msgs::Joy j;
  j.buttons = {1};
  pedal.publish(j);
  const auto first = collect(*backend, 0.3);
  REQUIRE(first.size() == 1);
  CHECK(first[0].kind == ConsoleInput::Kind::kAcknowledgePedal);
  CHECK(first[0].source == "pedal");
  CHECK(first[0].topic == "/footpedals/bicoag");
  CHECK(first[0].publisher == ros::this_node::getName());
  // Another node on the master presses the same pedal, 20 times a second.
  run_capture("/usr/bin/rostopic pub -r 20 /footpedals/bicoag sensor_msgs/Joy '{buttons: [1]}'", 4);
  CHECK(collect(*backend, 0.2).empty());
  // The pinned node still counts.
  pedal.publish(j);
  CHECK(collect(*backend, 0.3).size() == 1);
}

TEST_CASE("a fake ENABLED from a second node does not clear a real arm fault") {
  graph().start_fake({"--start-enabled"});
  auto settings = tg_test::fake_settings();
  settings.command_topic = "move_cp";
  settings.workspace_min_m = {-1.0, -1.0, -1.0};  // our own box lets it through on purpose
  settings.workspace_max_m = {1.0, 1.0, 1.0};
  auto backend = ros1::make_ros1_backend(settings);
  ros1::DvrkArm& arm = tg_test::activate(*backend);
  ArmCommand move;
  move.kind = CommandKind::kMove;
  move.goal = arm.state().measured;
  move.goal.position_m = Eigen::Vector3d(0.5, 0.0, -0.12);  // out of reach: the fake faults
  arm.command(move);
  arm.write();
  REQUIRE(wait_until(
      [&] {
        arm.read();
        return arm.state().operating == OperatingState::kFault;
      },
      3));
  drive(arm, 0.1, [] {});
  const std::string fault = arm.state().error;
  REQUIRE(fault.find("outside the reachable workspace") != std::string::npos);
  CHECK(arm.foreign_messages_refused() == 0);

  // Another node claims the arm is ENABLED and homed, 20 times a second.
  std::atomic<bool> done{false};
  std::thread spoof([&] {
    run_capture(
        "/usr/bin/rostopic pub -r 20 /PSM1/operating_state crtk_msgs/OperatingState "
        "'{state: ENABLED, is_homed: true}'",
        4);
    done = true;
  });
  bool cleared = false;
  while (!done) {
    arm.read();
    const ArmState s = arm.state();
    cleared = cleared || s.operating != OperatingState::kFault || s.error != fault;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  spoof.join();
  CHECK_FALSE(cleared);
  CHECK(arm.foreign_messages_refused() > 10);
}

TEST_CASE(
    "ros.arm_publisher names the node believed: a name or a prefix of the fake's "
    "works, another name believes nothing") {
  graph().start_fake({"--start-enabled"});
  for (const char* name : {"/fake_dvrk", "/fake_*"}) {
    INFO(name);
    auto settings = tg_test::fake_settings();
    settings.arm_publisher = name;
    auto backend = ros1::make_ros1_backend(settings);
    ros1::DvrkArm& arm = tg_test::activate(*backend);
    CHECK(arm.state().connected);
    CHECK(arm.foreign_messages_refused() == 0);
  }
  auto settings = tg_test::fake_settings();
  settings.arm_publisher = "/dvrk_*";
  settings.connect_timeout_s = 1.0;
  auto backend = ros1::make_ros1_backend(settings);
  backend->camera().activate();
  CHECK_THROWS_AS(backend->arm().activate(), HardwareError);
  CHECK(backend->arm().foreign_messages_refused() > 0);
}

TEST_CASE("a servo_cp reaches the robot's setpoint within a few servo periods") {
  graph().start_fake({"--start-enabled"});
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  backend->camera().activate();
  ros1::DvrkArm& arm = backend->arm();
  arm.activate();
  arm.read();
  Pose goal = arm.state().measured;
  std::vector<double> delays_ms;
  for (int i = 1; i <= 20; ++i) {
    goal.position_m.x() = 0.0002 * i;  // 0.2 mm steps
    arm.command(servo_to(goal));
    const auto t0 = std::chrono::steady_clock::now();
    arm.write();
    // The fake publishes setpoint_cp at 200 Hz, so the echo resolution is 5 ms.
    REQUIRE(wait_until([&] {
      return std::abs(arm.setpoint().position_m.x() - goal.position_m.x()) < 1e-9;
    }, 1.0));
    delays_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(delays_ms.begin(), delays_ms.end());
  MESSAGE("servo_cp -> setpoint_cp echo over loopback: median " << delays_ms[10] << " ms, max "
                                                                << delays_ms.back() << " ms");
  CHECK(delays_ms[10] < 50.0);
}

namespace {

/// Publishes servo_cp goals to the fake directly, as a client without our step limits would.
void raw_servo(const Pose& goal) {
  ros::NodeHandle nh;
  static ros::Publisher pub = nh.advertise<geometry_msgs::PoseStamped>("/PSM1/servo_cp", 10);
  REQUIRE(wait_until([] { return pub.getNumSubscribers() > 0; }, 5));
  geometry_msgs::PoseStamped m;
  m.header.stamp = ros::Time::now();
  m.pose.position.x = goal.position_m.x();
  m.pose.position.y = goal.position_m.y();
  m.pose.position.z = goal.position_m.z();
  m.pose.orientation.w = 1.0;
  pub.publish(m);
}

}  // namespace

TEST_CASE("the fake faults a servo_cp jump beyond its tracking limit, like a PSM") {
  graph().start_fake({"--start-enabled", "--tracking-limit", "0.005"});
  auto backend = ros1::make_ros1_backend(tg_test::fake_settings());
  ros1::DvrkArm& arm = tg_test::activate(*backend);
  Pose goal = arm.state().measured;
  goal.position_m.x() += 0.006;
  raw_servo(goal);
  REQUIRE(wait_until(
      [&] {
        arm.read();
        return arm.state().operating == OperatingState::kFault;
      },
      3));
  CHECK(arm.state().error.find("tracking error (servo_cp jump 6.00 mm > 5.0 mm)") !=
        std::string::npos);
}

TEST_CASE(
    "steps within ros.max_step_m go on servo_cp and larger ones on move_cp, never tripping the "
    "tracking limit") {
  graph().start_fake({"--start-enabled", "--tracking-limit", "0.005"});
  auto backend =
      ros1::make_ros1_backend(tg_test::fake_settings());  // max_step_m 4 mm
  ros1::DvrkArm& arm = tg_test::activate(*backend);
  const Pose start = arm.state().measured;
  // The loop's 10 mm clamp, and a step clamped to exactly the old 5 mm limit.
  for (double step_m : {0.010, 0.005, 0.0039, 0.010}) {
    Pose goal = arm.state().measured;
    goal.position_m.x() += step_m;
    arm.command(servo_to(goal));
    arm.write();
    REQUIRE(wait_until(
        [&] {
          arm.read();
          return (arm.state().measured.position_m - goal.position_m).norm() < 1e-4 &&
                 !arm.state().busy;
        },
        3));
  }
  CHECK(arm.commands_sent() == 4);
  CHECK(arm.moves_sent() == 3);  // 10, 5 and 10 mm went on move_cp; 3.9 mm on servo_cp
  CHECK(arm.state().operating == OperatingState::kEnabled);
  CHECK(arm.state().error.empty());
  CHECK(arm.state().measured.position_m.x() - start.position_m.x() ==
        doctest::Approx(0.0289).epsilon(0.01));
}

TEST_CASE("ros settings whose servo step is not a margin below the tracking limit are refused") {
  auto settings = tg_test::fake_settings();
  settings.max_step_m = 0.005;  // the old clamp, exactly at the PSM's 5 mm tracking limit
  CHECK(ros1::step_settings_problem(settings).has_value());
  CHECK_THROWS_WITH_AS(
      ros1::make_ros1_backend(settings),
      doctest::Contains("ros.max_step_m 5.0 mm is above 80 % of the PSM's 5.0 mm tracking limit"),
      ConfigError);
  settings.max_step_m = 0.004;
  CHECK_FALSE(ros1::step_settings_problem(settings).has_value());
}
