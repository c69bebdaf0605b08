#include "tissueguard/core/command_gate.h"

#include <cstdio>

namespace tissueguard::hw {

StepSize step_size(const Pose& from, const Pose& to) {
  StepSize s;
  s.translation_m = (to.position_m - from.position_m).norm();
  s.rotation_rad = to.orientation.normalized().angularDistance(from.orientation.normalized());
  return s;
}

bool within_step(const StepSize& s, const ArmLimits& l) {
  return s.translation_m <= l.max_step_translation_m + 1e-9 &&
         s.rotation_rad <= l.max_step_rotation_rad + 1e-9;
}

bool inside_workspace(const Eigen::Vector3d& p, const ArmLimits& l) {
  for (int i = 0; i < 3; ++i)
    if (p[i] < l.workspace_min_m[i] - 1e-9 || p[i] > l.workspace_max_m[i] + 1e-9) return false;
  return true;
}

GateVerdict gate_command(const ArmCommand& cmd, const GateInputs& in, const GateSettings& s) {
  GateVerdict v;
  if (in.not_ours) {
    v.refusal = *in.not_ours;
    return v;
  }
  if (!in.have_state || in.operating != OperatingState::kEnabled) {
    v.refusal = std::string("operating_state is ") + to_string(in.operating);
    return v;
  }
  if (!in.homed) {
    v.refusal = "arm is not homed";
    return v;
  }
  if (in.measured_age_s < 0.0 || in.measured_age_s > s.max_measured_age_s) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "measured_cp older than %.2f s", s.max_measured_age_s);
    v.refusal = buf;
    return v;
  }
  if (cmd.kind == CommandKind::kServo || cmd.kind == CommandKind::kMove) {
    if (!inside_workspace(cmd.goal.position_m, s.limits)) {
      v.refusal = "goal outside the workspace box";
      return v;
    }
    // Measured from the newest pose, not the one the goal was planned from: the arm may have
    // moved since (e.g. the surgeon's last teleop motion).
    v.as_move = s.always_move || cmd.kind == CommandKind::kMove ||
                !within_step(step_size(in.measured, cmd.goal), s.limits);
  }
  return v;
}

}  // namespace tissueguard::hw
