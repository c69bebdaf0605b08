#pragma once
// How a simulated gripper moves from one pose to another: a straight line with a slerp of the
// orientation, cut into FEM steps of at most `max_step_m` / `max_step_rad` and at least
// `min_steps`. The simulated arm, goal-making, the dataset generator and the simulated surgeon
// all move the gripper with this one piece of code.
#include <Eigen/Geometry>

namespace tissueguard::hw::sim {

struct MotionLimits {
  double max_step_m{0.004};    ///< per FEM step [m]
  double max_step_rad{0.03};   ///< per FEM step [rad]
  int min_steps{8};            ///< a move takes at least this many steps
};

class GripperMotion {
 public:
  GripperMotion() = default;
  /// Plans a move from `from` to `to`.
  GripperMotion(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to, const MotionLimits& l);
  /// The pose at the end of the next step (and advances); the goal once done.
  Eigen::Isometry3d next();
  bool done() const { return step_ >= steps_; }
  int steps() const { return steps_; }
  int step() const { return step_; }
  const Eigen::Isometry3d& goal() const { return to_; }
  /// The pose at fraction s in [0, 1] of the move.
  Eigen::Isometry3d at(double s) const;

 private:
  Eigen::Isometry3d from_{Eigen::Isometry3d::Identity()};
  Eigen::Isometry3d to_{Eigen::Isometry3d::Identity()};
  int steps_{0};
  int step_{0};
};

/// Rotation angle between two orientations [rad].
double rotation_angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

/// At most `max_m` and `max_rad` from `from` towards `to` (the servo step of a teleoperator).
Eigen::Isometry3d step_towards(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to,
                               double max_m, double max_rad);

}  // namespace tissueguard::hw::sim
