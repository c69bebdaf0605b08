#pragma once
#include <Eigen/Core>
#include <vector>

namespace tissueguard {

/// One ensemble member's predicted end-effector motion (the action A = [R p; 0 1]).
/// Frame: the robot base frame, applied at the tool tip (see docs/frames.md).
struct MemberPrediction {
  Eigen::Vector3d translation_mm{Eigen::Vector3d::Zero()};  ///< p_i [mm]
  Eigen::Matrix3d rotation{Eigen::Matrix3d::Identity()};    ///< R_i, orthonormal, det +1
};

using MemberPredictions = std::vector<MemberPrediction>;

}  // namespace tissueguard
