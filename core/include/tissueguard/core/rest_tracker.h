#pragma once
// When a tool came to rest, from its stream of measured poses: the time since which every
// pose has stayed within a band of the pose that started the rest. A real-time loop decides
// only on a frame taken a settling time after that (a frame of a tissue still being pulled is
// not the state the step was planned for).
#include "tissueguard/core/pose.h"

namespace tissueguard::hw {

/// Not thread-safe: the owner serialises update() and since_s() (the ROS arm: its mutex).
class RestTracker {
 public:
  /// @param band_m, band_rad how far a pose may wander and still be at rest [m, rad] (> 0:
  /// above the measurement's own noise); @throw ConfigError otherwise.
  explicit RestTracker(double band_m = 1e-4, double band_rad = 1e-3);

  /// A measured pose at `stamp_s` [s] (> 0, not decreasing; others are ignored).
  void update(const Pose& pose, double stamp_s);
  /// Marks the tool as moving (a trajectory is running): the rest restarts at the next pose.
  void moving();
  /// The stamp since which the tool has been at rest [s]; 0 before the first pose or while
  /// it moves.
  double since_s() const { return since_s_; }

 private:
  double band_m_, band_rad_;
  Pose anchor_;
  bool have_anchor_{false};
  double since_s_{0.0};
  double last_s_{0.0};
};

}  // namespace tissueguard::hw
