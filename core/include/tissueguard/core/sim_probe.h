#pragma once
// What only a simulator can give: ground truth about the tissue, and fault injection. The
// loop records what the probe says and never acts on it; a robot has no probe (a backend's
// probe is null), so nothing that drives the arm may depend on one.
#include <Eigen/Geometry>
#include <cstddef>
#include <string>
#include <vector>

#include "tissueguard/core/point_cloud.h"

namespace tissueguard::hw {

class SimProbe {
 public:
  virtual ~SimProbe() = default;
  /// Injects a fault by name (docs/headless.md); @throw HardwareError for an unknown one.
  virtual void inject(const std::string& fault, double value) = 0;
  /// The FEM broke down (the simulated tissue tore).
  virtual bool tissue_torn() const = 0;
  /// The mean distance between corresponding surface nodes of the tissue now and of the
  /// goal state [mm].
  virtual double node_distance_mm() const = 0;
  /// A second capture of the settled goal state (the camera's noise floor).
  virtual CameraFrame goal_frame_again() = 0;
  /// The right arm's goal waypoints [base frame]; only the oracle policy reads them.
  virtual std::vector<Eigen::Isometry3d> goal_waypoints() const = 0;
};

/// What only a replay can say: how the replay compares with its record.
class ReplayProbe {
 public:
  virtual ~ReplayProbe() = default;
  /// Commands that differed from the recorded ones so far.
  virtual std::size_t divergences() const = 0;
  /// The size of a torn tail of the record's frames.bin [bytes] (no step refers to it).
  virtual std::size_t torn_frame_bytes() const = 0;
};

}  // namespace tissueguard::hw
