#pragma once
#include <Eigen/Core>

namespace tissueguard {

/// What one DeformerNet forward takes, already pre-processed (base frame, object shifted
/// near the origin as in training). current: 4 x P (xyz [m] + manipulation-point channel
/// in {0,1}); bimanual: 5 x P (one channel per grasp). goal: 3 x P xyz [m].
struct NetworkInput {
  Eigen::MatrixXf current;
  Eigen::MatrixXf goal;
};

}  // namespace tissueguard
