#pragma once
// How far a tissue shape is from its goal.
#include <Eigen/Core>

namespace tissueguard::cloud {

struct ShapeDistance {
  double chamfer_mm{0};  ///< mean symmetric Chamfer: (mean_a min_b |a-b| + mean_b min_a |a-b|)/2 [mm]
  /// The reference DeformerNet measure: L2 norm of the vector of goal->current
  /// nearest-neighbour distances [m]; depends on the point count (1024 in the reference).
  double reference_m{0};
  double goal_to_current_mean_mm{0};
};

/// Both measures between a current and a goal cloud [m]. Throws CloudError on an empty one.
ShapeDistance shape_distance(const Eigen::Matrix3Xf& current_m, const Eigen::Matrix3Xf& goal_m);

}  // namespace tissueguard::cloud
