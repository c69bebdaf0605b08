#include "tissueguard/hw/sim/sim_arm.h"

#include <algorithm>
#include <sstream>

#include "tissueguard/core/command_gate.h"
#include "tissueguard/core/error.h"
#include "tissueguard/hw/sim/gripper_motion.h"

namespace tissueguard::hw::sim {

SimArm::SimArm(std::string name, ArmLimits limits, double max_rate_rad_s, const double* clock_s)
    : name_(std::move(name)), limits_(limits), max_rate_rad_s_(max_rate_rad_s), clock_(clock_s) {
  state_.operating = OperatingState::kDisabled;
}

void SimArm::configure() {
  configured_ = true;
  state_.connected = true;
  state_.operating = OperatingState::kDisabled;
  read();
}

void SimArm::activate() {
  if (!configured_) configure();
  active_ = true;
  state_.operating = OperatingState::kEnabled;
  state_.homed = true;
  state_.error.clear();
  read();
}

void SimArm::deactivate() {
  goal_ = pose_;
  queue_.clear();
  pending_ = {};
  active_ = false;
  state_.operating = OperatingState::kDisabled;
  state_.teleop_following = false;
}

void SimArm::read() {
  const double t = now();
  if (t < disconnect_until_) {
    state_.connected = false;  // no update: the stamp stops
    return;
  }
  state_.connected = configured_;
  if (t < fault_until_) {
    state_.operating = OperatingState::kFault;
    state_.error = "injected fault";
  } else if (state_.operating == OperatingState::kFault) {
    state_.operating = active_ ? OperatingState::kEnabled : OperatingState::kDisabled;
    state_.error.clear();
  }
  state_.measured = Pose::from_isometry(pose_);
  state_.stamp_s = t > 0 ? t : 1e-9;  // 0 means invalid
  state_.busy = moving();
  state_.at_rest_since_s = state_.busy ? 0.0 : rest_since_s_;
}

void SimArm::command(const ArmCommand& cmd) {
  if (cmd.kind == CommandKind::kNone) return;
  if (cmd.kind != CommandKind::kHold && !cmd.goal.finite())
    throw HardwareError(name_ + ": command with a non-finite pose");
  pending_ = cmd;
}

std::optional<std::string> SimArm::refusal(const ArmCommand& cmd) const {
  if (state_.operating != OperatingState::kEnabled)
    return std::string("arm is ") + to_string(state_.operating);
  if (cmd.kind == CommandKind::kHold) return std::nullopt;
  // The same workspace and step rules as the dVRK backend's gate (command_gate.h).
  const Eigen::Vector3d p = cmd.goal.position_m;
  if (!inside_workspace(p, limits_)) {
    std::ostringstream m;
    m << "goal (" << p.transpose() << ") m is outside the workspace";
    return m.str();
  }
  if (cmd.kind == CommandKind::kServo) {
    const StepSize st = step_size(Pose::from_isometry(pose_), cmd.goal);
    if (!within_step(st, limits_)) {
      std::ostringstream m;
      m << "servo step of " << st.translation_m * 1000 << " mm / " << st.rotation_rad
        << " rad exceeds the step limits (" << limits_.max_step_translation_m * 1000 << " mm / "
        << limits_.max_step_rotation_rad << " rad)";
      return m.str();
    }
  }
  return std::nullopt;
}

CommandResult SimArm::write_command() {
  if (pending_.kind == CommandKind::kNone) return CommandResult::sent();
  const ArmCommand cmd = pending_;
  pending_ = {};
  if (auto why = refusal(cmd)) return CommandResult::refused(*why);
  const Eigen::Isometry3d goal = cmd.kind == CommandKind::kHold ? pose_ : cmd.goal.isometry();
  if (cmd.kind == CommandKind::kHold) queue_.clear();
  const double lag = now() < lag_until_ ? lag_s_ : 0.0;
  queue_.push_back({now() + lag, goal});
  return CommandResult::sent();
}

bool SimArm::set_teleop(bool enabled) {
  state_.teleop_following = enabled;
  return true;
}

const Eigen::Isometry3d& SimArm::tick(double dt) {
  while (!queue_.empty() && queue_.front().apply_at_s <= now() + 1e-12) {
    goal_ = queue_.front().goal;
    queue_.pop_front();
  }
  if (state_.operating == OperatingState::kFault || now() < fault_until_) {
    goal_ = pose_;  // a faulted arm stops where it is
    queue_.clear();
    return pose_;
  }
  const double max_m = limits_.max_speed_m_s * dt, max_rad = max_rate_rad_s_ * dt;
  // The last step lands on the goal exactly: an interpolated pose is a rounding error away
  // from it, and that error would keep the move (and a move_cp's busy) running for ever.
  if ((goal_.translation() - pose_.translation()).norm() <= max_m &&
      rotation_angle(goal_.rotation(), pose_.rotation()) <= max_rad)
    pose_ = goal_;
  else
    pose_ = step_towards(pose_, goal_, max_m, max_rad);
  // The clock is this step's start: the pose reached is the one at its end.
  if (moving())
    rest_since_s_ = 0.0;
  else if (rest_since_s_ == 0.0)
    rest_since_s_ = std::max(now() + dt, 1e-9);
  return pose_;
}

void SimArm::place(const Eigen::Isometry3d& pose) {
  pose_ = goal_ = pose;
  rest_since_s_ = std::max(now(), 1e-9);
  queue_.clear();
  pending_ = {};
  state_.measured = Pose::from_isometry(pose_);
}

void SimArm::drive_to(const Eigen::Isometry3d& goal) {
  goal_ = goal;
  queue_.clear();
}

bool SimArm::moving() const {
  if (!queue_.empty()) return true;
  // Exact: every path to the goal ends on it (tick's last step, place, hold).
  return !(goal_.matrix().array() == pose_.matrix().array()).all();
}

void SimArm::inject_fault(double until_s) { fault_until_ = until_s; }
void SimArm::inject_disconnect(double until_s) { disconnect_until_ = until_s; }
void SimArm::inject_lag(double lag_s, double until_s) {
  lag_s_ = lag_s;
  lag_until_ = until_s;
}
void SimArm::clear_faults() {
  fault_until_ = disconnect_until_ = lag_until_ = -1;
  lag_s_ = 0;
}

}  // namespace tissueguard::hw::sim
