// The arm backends' shared gate, without a device: what is refused, and what goes on the
// planner instead of servo.
#include "tissueguard/core/command_gate.h"

#include <doctest/doctest.h>

#include <cmath>

using namespace tissueguard;
using namespace tissueguard::hw;

namespace {
GateInputs ready_at(const Eigen::Vector3d& p) {
  GateInputs in;
  in.have_state = true;
  in.operating = OperatingState::kEnabled;
  in.homed = true;
  in.measured_age_s = 0.01;
  in.measured.position_m = p;
  return in;
}
ArmCommand servo_to(const Eigen::Vector3d& p) {
  ArmCommand c;
  c.kind = CommandKind::kServo;
  c.goal.position_m = p;
  return c;
}
GateSettings settings() {
  GateSettings s;
  s.limits.max_step_translation_m = 0.004;
  s.limits.max_step_rotation_rad = 0.05;
  s.max_measured_age_s = 0.1;
  return s;
}
}  // namespace

TEST_CASE("a ready arm takes a small servo step on servo and a large one on the planner") {
  const GateInputs in = ready_at({0, 0, 0.05});
  GateVerdict v = gate_command(servo_to({0.003, 0, 0.05}), in, settings());
  CHECK_FALSE(v.refusal.has_value());
  CHECK_FALSE(v.as_move);
  v = gate_command(servo_to({0.006, 0, 0.05}), in, settings());
  CHECK_FALSE(v.refusal.has_value());
  CHECK(v.as_move);
  ArmCommand turn = servo_to({0, 0, 0.05});
  turn.goal.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.06, Eigen::Vector3d::UnitZ()));
  CHECK(gate_command(turn, in, settings()).as_move);  // the rotation alone is too large
  GateSettings all_move = settings();
  all_move.always_move = true;
  CHECK(gate_command(servo_to({0.001, 0, 0.05}), in, all_move).as_move);
}

TEST_CASE("every state that must not move the arm refuses, each with its reason") {
  const ArmCommand c = servo_to({0, 0, 0.05});
  GateInputs in = ready_at({0, 0, 0.05});
  in.not_ours = "teleop MTMR_PSM1 is following";
  CHECK(gate_command(c, in, settings()).refusal == "teleop MTMR_PSM1 is following");
  in = ready_at({0, 0, 0.05});
  in.operating = OperatingState::kFault;
  CHECK(gate_command(c, in, settings()).refusal == "operating_state is FAULT");
  in = ready_at({0, 0, 0.05});
  in.have_state = false;
  CHECK(gate_command(c, in, settings()).refusal.has_value());
  in = ready_at({0, 0, 0.05});
  in.homed = false;
  CHECK(gate_command(c, in, settings()).refusal == "arm is not homed");
  in = ready_at({0, 0, 0.05});
  in.measured_age_s = 0.5;
  CHECK(gate_command(c, in, settings()).refusal == "measured_cp older than 0.10 s");
  in.measured_age_s = -1;  // never received
  CHECK(gate_command(c, in, settings()).refusal.has_value());
  in = ready_at({0, 0, 0.05});
  CHECK(gate_command(servo_to({0.5, 0, 0.05}), in, settings()).refusal ==
        "goal outside the workspace box");
}

TEST_CASE("the step and workspace checks that the simulated arm shares") {
  ArmLimits l;
  l.max_step_translation_m = 0.01;
  l.max_step_rotation_rad = 0.1;
  Pose a, b;
  b.position_m = {0.006, 0.008, 0};
  b.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()));
  const StepSize s = step_size(a, b);
  CHECK(s.translation_m == doctest::Approx(0.010));
  CHECK(s.rotation_rad == doctest::Approx(0.1));
  CHECK(within_step(s, l));  // the limits are inclusive
  b.position_m.x() = 0.0061;
  CHECK_FALSE(within_step(step_size(a, b), l));
  CHECK(inside_workspace(l.workspace_max_m, l));
  CHECK_FALSE(inside_workspace(l.workspace_max_m + Eigen::Vector3d(0, 0, 1e-6), l));
}
