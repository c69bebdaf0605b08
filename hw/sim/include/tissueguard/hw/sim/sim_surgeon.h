#pragma once
// The simulated surgeon: an oracle teleoperator that knows how the goal was made (the
// gripper waypoints of the goal motion) and drives its arm through the remaining waypoints
// from whatever state it takes over in, in servo steps within the arm's limits. Where its arm
// holds the tissue elsewhere than the grasp that made the goal, it first regrasps there, as
// a surgeon at the console would.
#include <functional>
#include <vector>

#include "tissueguard/core/teleop.h"
#include "tissueguard/hw/sim/gripper_motion.h"

namespace tissueguard::hw::sim {

/// How the simulated surgeon moves its hold to the grasp that made the goal: it puts the
/// tissue down where its arm took hold (let go while stretched, the simulated tissue would
/// snap back and break down), the backend lets go, says where that grasp point is now, and
/// takes hold there.
struct Regrasp {
  Eigen::Isometry3d put_down;  ///< the pose the arm took hold at [base]
  std::function<void()> release;
  std::function<Eigen::Isometry3d()> hold_pose;  ///< the gripper pose at that point now [base]
  std::function<void(const Eigen::Isometry3d&)> take_hold;
};

class SimSurgeon : public Teleop {
 public:
  /// `waypoints` are those of the grasp that made the goal; with `regrasp` the arm moves its
  /// hold there before driving through them.
  SimSurgeon(std::string arm, std::vector<Eigen::Isometry3d> waypoints, double step_m,
             double step_rad, double tolerance_m = 5e-4, double tolerance_rad = 5e-3,
             std::optional<Regrasp> regrasp = std::nullopt);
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
  std::optional<Regrasp> regrasp_;
  enum class Hold { kPutDown, kReach, kHeld } hold_{Hold::kHeld};
  std::size_t index_{0};
  bool finished_{false};
};

}  // namespace tissueguard::hw::sim
