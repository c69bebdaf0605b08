#pragma once
// Turning the ensemble's aggregate action into one safe arm goal.
// Frames: the action (p-hat, R-hat) is expressed in the robot base frame, as the labels
// were made in training: p = p_final - p_current, R = R_final * R_current^T. So the goal is
//   position_goal = position + clamp(p-hat),   R_goal = clamp(R-hat) * R_current.
#include <string>

#include "tissueguard/core/pose.h"
#include "tissueguard/core/uncertainty.h"

namespace tissueguard {

struct StepLimits {
  double max_translation_m{0.010};  ///< per step [m]
  double max_rotation_rad{0.5236};  ///< per step [rad] (the reference clips at pi/6)
  Eigen::Vector3d workspace_min_m{-0.15, -0.15, -0.01};  ///< base frame [m]
  Eigen::Vector3d workspace_max_m{0.15, 0.15, 0.20};
};

struct StepPlan {
  Pose goal;  ///< base frame [m]
  Eigen::Vector3d applied_translation_m{Eigen::Vector3d::Zero()};
  double applied_rotation_rad{0};
  bool clamped_translation{false};
  bool clamped_rotation{false};
  bool clamped_workspace{false};
  std::string note;  ///< what was clamped, for the record
};

/// Plans the next goal: `gain` (0 < gain <= 1) of the action's translation and rotation
/// angle, then clamped. A gain below 1 averages the prediction's frame-to-frame noise over
/// steps near the goal. Throws EnsembleError when the action is non-finite, the gain is
/// outside (0, 1], or the measured pose is outside the workspace by more than 1 cm (an
/// impossible step: go to HOLD).
StepPlan plan_step(const Pose& measured, const EnsembleEstimate& action, const StepLimits& limits,
                   double gain = 1.0);

}  // namespace tissueguard
