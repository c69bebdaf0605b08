// The simulated PSM: lifecycle, limits, speed, faults, and the simulated surgeon.
#include "tissueguard/hw/sim/sim_arm.h"

#include <doctest/doctest.h>

#include <cmath>
#include <memory>

#include "tissueguard/core/error.h"
#include "tissueguard/hw/sim/gripper_motion.h"
#include "tissueguard/hw/sim/sim_surgeon.h"

using namespace tissueguard;
using namespace tissueguard::hw;
using namespace tissueguard::hw::sim;

namespace {
struct Rig {
  double clock{0};
  ArmLimits lim;
  std::unique_ptr<SimArm> arm;
  Rig() {
    lim.max_speed_m_s = 0.08;
    lim.max_step_translation_m = 0.03;
    arm = std::make_unique<SimArm>("PSM1", lim, 0.6, &clock);
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.translation() = Eigen::Vector3d(0, 0, 0.05);
    arm->place(p);
  }
  // Ticks at 0.05 s like the FEM for `s` seconds.
  void run(double s) {
    for (int i = 0; i < static_cast<int>(std::lround(s / 0.05)); ++i) {
      clock += 0.05;
      arm->tick(0.05);
    }
  }
  static Pose at(double x, double y, double z) {
    Pose p;
    p.position_m = {x, y, z};
    return p;
  }
};
}  // namespace

TEST_CASE("the arm refuses commands until it is activated, then reports ENABLED") {
  Rig r;
  CHECK(r.arm->state().operating == OperatingState::kDisabled);
  const CommandResult before = r.arm->send({CommandKind::kServo, Rig::at(0, 0, 0.06)});
  CHECK(before.status == CommandResult::Status::kRefused);
  CHECK(before.reason == "arm is DISABLED");
  r.arm->configure();
  r.arm->activate();
  r.arm->read();
  CHECK(r.arm->state().operating == OperatingState::kEnabled);
  CHECK(r.arm->state().connected);
  CHECK(r.arm->send({CommandKind::kServo, Rig::at(0, 0, 0.06)}).was_sent());
}

TEST_CASE("servo steps over the limit, goals outside the workspace and NaN poses are refused") {
  Rig r;
  r.arm->activate();
  // 3 cm step limit: 2.9 cm passes, 3.1 cm does not.
  CHECK(r.arm->send({CommandKind::kServo, Rig::at(0.029, 0, 0.05)}).was_sent());
  const CommandResult far = r.arm->send({CommandKind::kServo, Rig::at(0.031, 0, 0.05)});
  CHECK(far.was_refused());
  CHECK(far.reason.find("exceeds the step limits") != std::string::npos);
  // A move may go further, but not out of the workspace (x <= 0.15 m).
  CHECK(r.arm->send({CommandKind::kMove, Rig::at(0.10, 0, 0.05)}).was_sent());
  const CommandResult out = r.arm->send({CommandKind::kMove, Rig::at(0.16, 0, 0.05)});
  CHECK(out.was_refused());
  CHECK(out.reason.find("outside the workspace") != std::string::npos);
  // A non-finite pose is an error of the caller, not a rule of the arm: it throws.
  CHECK_THROWS_AS(r.arm->command({CommandKind::kMove, Rig::at(NAN, 0, 0.05)}), HardwareError);
  CHECK(r.arm->send({CommandKind::kMove, Rig::at(NAN, 0, 0.05)}).status ==
        CommandResult::Status::kError);
}

TEST_CASE("the gripper moves at the speed limit and stops on the goal") {
  Rig r;
  r.arm->activate();
  r.arm->command({CommandKind::kMove, Rig::at(0.10, 0, 0.05)});
  r.arm->write();
  r.run(0.5);
  // 0.08 m/s for 0.5 s: 4 cm along x.
  CHECK(r.arm->pose().translation().x() == doctest::Approx(0.04).epsilon(1e-9));
  CHECK(r.arm->moving());
  r.run(1.0);  // 10 cm take 1.25 s in all
  CHECK(r.arm->pose().translation().x() == doctest::Approx(0.10).epsilon(1e-9));
  CHECK_FALSE(r.arm->moving());
  r.arm->read();
  CHECK(r.arm->state().measured.position_m.x() == doctest::Approx(0.10));
}

TEST_CASE("an injected fault stops the arm and reports FAULT until it is over") {
  Rig r;
  r.arm->activate();
  r.arm->command({CommandKind::kMove, Rig::at(0.10, 0, 0.05)});
  r.arm->write();
  r.run(0.25);  // 2 cm
  r.arm->inject_fault(r.clock + 0.5);
  r.arm->read();
  CHECK(r.arm->state().operating == OperatingState::kFault);
  r.run(0.25);
  CHECK(r.arm->pose().translation().x() == doctest::Approx(0.02).epsilon(1e-9));
  CHECK(r.arm->send({CommandKind::kServo, Rig::at(0.03, 0, 0.05)}).reason == "arm is FAULT");
  r.run(0.5);
  r.arm->read();
  CHECK(r.arm->state().operating == OperatingState::kEnabled);
}

TEST_CASE("a disconnected arm's state stops updating; a lagging arm acts late") {
  Rig r;
  r.arm->activate();
  r.run(0.1);
  r.arm->read();
  const double stamp = r.arm->state().stamp_s;
  r.arm->inject_disconnect(r.clock + 1.0);
  r.run(0.5);
  r.arm->read();
  CHECK_FALSE(r.arm->state().connected);
  CHECK(r.arm->state().stamp_s == stamp);
  r.run(0.6);
  r.arm->read();
  CHECK(r.arm->state().connected);
  CHECK(r.arm->state().stamp_s > stamp);

  r.arm->inject_lag(0.5, r.clock + 10);
  r.arm->command({CommandKind::kServo, Rig::at(0.02, 0, 0.05)});
  r.arm->write();
  r.run(0.4);
  CHECK(r.arm->pose().translation().x() == doctest::Approx(0.0));  // not yet
  r.run(0.5);
  CHECK(r.arm->pose().translation().x() > 0.0);
}

TEST_CASE("the simulated surgeon drives the arm through every waypoint from anywhere") {
  Rig r;
  r.arm->activate();
  std::vector<Eigen::Isometry3d> way(3, Eigen::Isometry3d::Identity());
  way[0].translation() = Eigen::Vector3d(0, 0, 0.09);
  way[1].translation() = Eigen::Vector3d(0.06, 0, 0.09);
  way[2].translation() = Eigen::Vector3d(0.06, 0, 0.07);
  way[2].linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()).toRotationMatrix();
  SimSurgeon s("PSM1", way, 0.01, 0.2);
  // Start from an arbitrary pose, not the one the goal was made from.
  Eigen::Isometry3d odd = Eigen::Isometry3d::Identity();
  odd.translation() = Eigen::Vector3d(-0.03, 0.04, 0.03);
  r.arm->place(odd);
  int commands = 0;
  for (int i = 0; i < 500 && !s.finished(); ++i) {
    r.arm->read();
    auto g = s.next_goal(r.arm->state().measured, r.clock);
    if (!g) break;
    r.arm->command({CommandKind::kServo, *g});
    r.arm->write();
    ++commands;
    r.run(0.25);
  }
  CHECK(s.finished());
  CHECK((r.arm->pose().translation() - way[2].translation()).norm() < 1e-3);
  CHECK(rotation_angle(r.arm->pose().rotation(), way[2].rotation()) < 0.01);
  // The path is ~0.07 + 0.06 + 0.02 m in steps of at most 1 cm: at least 15 commands.
  CHECK(commands >= 15);
}

TEST_CASE(
    "the arm reports since when it has been at rest: from its start, and from where a move "
    "ended") {
  Rig r;
  r.arm->configure();
  r.arm->activate();
  r.arm->read();
  CHECK(r.arm->state().at_rest_since_s > 0);  // placed, never moved
  CHECK(r.arm->state().at_rest_since_s < 1e-6);
  r.clock = 1.0;
  REQUIRE(r.arm->send({CommandKind::kMove, Rig::at(0, 0, 0.058)}).was_sent());  // 8 mm: 0.1 s
  r.run(0.05);
  r.arm->read();
  CHECK(r.arm->state().busy);
  CHECK(r.arm->state().at_rest_since_s == 0.0);  // moving
  r.run(0.5);
  r.arm->read();
  CHECK_FALSE(r.arm->state().busy);
  CHECK(r.arm->state().at_rest_since_s == doctest::Approx(1.1).epsilon(0.06));
}

TEST_CASE("a move ends on its goal exactly, whatever its rotation: it never stays busy") {
  Rig r;
  r.arm->activate();
  // Rotations whose interpolation lands a rounding error away from the goal.
  for (int k = 1; k <= 40; ++k) {
    Pose g = Rig::at(0.001 * (k % 7), -0.002 * (k % 5), 0.05 + 0.0005 * k);
    g.orientation =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.013 * k, Eigen::Vector3d(1, k, 2).normalized()));
    REQUIRE(r.arm->send({CommandKind::kMove, g}).was_sent());
    r.run(1.0);
    r.arm->read();
    INFO("goal " << k);
    CHECK_FALSE(r.arm->state().busy);
    CHECK((r.arm->pose().translation() - g.position_m).norm() == 0.0);
  }
}
