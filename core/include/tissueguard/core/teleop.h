#pragma once
#include <optional>
#include <string>

#include "tissueguard/core/pose.h"

namespace tissueguard::hw {

/// The source of human commands for an arm in teleoperation. In simulation: the
/// simulated surgeon or keyboard jogging; on the dVRK the master console drives the PSM
/// directly and this only reports that it does.
class Teleop {
 public:
  Teleop() = default;
  Teleop(const Teleop&) = delete;
  Teleop& operator=(const Teleop&) = delete;
  virtual ~Teleop() = default;
  /// The next goal pose for the arm [m, base frame], given its measured pose; nullopt when
  /// the human is not moving it.
  virtual std::optional<Pose> next_goal(const Pose& measured, double now_s) = 0;
  /// True when the human reports the task finished.
  virtual bool finished() const = 0;
  virtual std::string describe() const = 0;
};

}  // namespace tissueguard::hw
