#pragma once
// The simulated PSM: a kinematic gripper that moves towards its commanded pose within the
// arm's limits and speed, one FEM step at a time (the backend calls tick()). Faults can be
// injected: FAULT state, a disconnect (its state stops updating), and lag (commands take
// effect late).
#include <deque>
#include <optional>
#include <string>

#include "tissueguard/core/arm.h"

namespace tissueguard::hw::sim {

class SimArm : public Arm {
 public:
  SimArm(std::string name, ArmLimits limits, double max_rate_rad_s, const double* clock_s);

  // hw::Arm
  std::string name() const override { return name_; }
  ArmState state() const override { return state_; }
  ArmLimits limits() const override { return limits_; }
  /// Queues the command; throws HardwareError for a non-finite pose.
  void command(const ArmCommand& cmd) override;
  /// servo: a goal within the step limits and the workspace; move: any goal in the
  /// workspace; hold: stay. Refused (never applied): a goal outside the workspace, a servo
  /// step over the limits, any command while the arm is not enabled.
  CommandResult write_command() override;
  bool set_teleop(bool enabled) override;
  void configure() override;
  void activate() override;
  void read() override;
  void deactivate() override;

  // The simulation side.
  /// Moves the gripper one step of dt towards the active goal (speed-limited); returns it.
  const Eigen::Isometry3d& tick(double dt);
  /// Places the gripper (no motion), e.g. at the grasp; clears any goal.
  void place(const Eigen::Isometry3d& pose);
  /// Sets the goal directly (goal-making and tests; bypasses lifecycle and lag).
  void drive_to(const Eigen::Isometry3d& goal);
  bool moving() const;
  const Eigen::Isometry3d& pose() const { return pose_; }

  void inject_fault(double until_s);
  void inject_disconnect(double until_s);
  void inject_lag(double lag_s, double until_s);
  void clear_faults();

 private:
  double now() const { return clock_ ? *clock_ : 0.0; }
  /// Why `cmd` must not be applied now, or nothing.
  std::optional<std::string> refusal(const ArmCommand& cmd) const;
  std::string name_;
  ArmLimits limits_;
  double max_rate_rad_s_;
  const double* clock_;
  ArmState state_;
  ArmCommand pending_;
  struct Queued {
    double apply_at_s;
    Eigen::Isometry3d goal;
  };
  std::deque<Queued> queue_;  ///< accepted goals waiting out the lag
  Eigen::Isometry3d pose_{Eigen::Isometry3d::Identity()};
  Eigen::Isometry3d goal_{Eigen::Isometry3d::Identity()};
  bool configured_{false};
  bool active_{false};
  double fault_until_{-1}, disconnect_until_{-1}, lag_until_{-1}, lag_s_{0};
  double rest_since_s_{1e-9};  ///< end of the last motion (sim clock) [s]; 0 while moving
};

}  // namespace tissueguard::hw::sim
