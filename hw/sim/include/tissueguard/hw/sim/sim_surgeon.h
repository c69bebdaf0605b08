#pragma once
// The simulated surgeon: an oracle teleoperator that knows how the goal was made (the
// gripper waypoints of the goal motion) and drives its arm through the remaining waypoints
// from whatever state it takes over in, in servo steps within the arm's limits.
#include <vector>

#include "tissueguard/core/teleop.h"
#include "tissueguard/hw/sim/gripper_motion.h"

namespace tissueguard::hw::sim {

class SimSurgeon : public Teleop {
 public:
  SimSurgeon(std::string arm, std::vector<Eigen::Isometry3d> waypoints, double step_m,
             double step_rad, double tolerance_m = 5e-4, double tolerance_rad = 5e-3);
  /// The next servo goal towards the current waypoint; nullopt once the last is reached.
  std::optional<Pose> next_goal(const Pose& measured, double now_s) override;
  bool finished() const override { return finished_; }
  std::string describe() const override;
  const std::vector<Eigen::Isometry3d>& waypoints() const { return waypoints_; }
  void restart();

 private:
  std::string arm_;
  std::vector<Eigen::Isometry3d> waypoints_;
  double step_m_, step_rad_, tol_m_, tol_rad_;
  std::size_t index_{0};
  bool finished_{false};
};

}  // namespace tissueguard::hw::sim
