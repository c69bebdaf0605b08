#include "tissueguard/core/servo_step.h"

#include <Eigen/Geometry>
#include <cmath>
#include <sstream>
#include <string>

#include "tissueguard/core/error.h"

namespace tissueguard {

StepPlan plan_step(const Pose& measured, const EnsembleEstimate& action, const StepLimits& limits,
                   double gain) {
  if (!measured.finite()) throw EnsembleError("measured pose is not finite");
  if (!measured.valid()) {
    std::ostringstream m;
    m << "measured orientation is not a unit quaternion (norm " << measured.orientation.norm()
      << "): the tool's orientation is unknown";
    throw EnsembleError(m.str());
  }
  if (!(gain > 0.0 && gain <= 1.0))
    throw EnsembleError("step gain " + std::to_string(gain) + " is outside (0, 1]");
  if (!action.translation_mm.allFinite() || !action.rotation.allFinite())
    throw EnsembleError("ensemble action is not finite");
  // Its angle is what the rotation clamp limits; a matrix that is not a rotation has none.
  if ((action.rotation.transpose() * action.rotation - Eigen::Matrix3d::Identity()).norm() >
          1e-3 ||
      action.rotation.determinant() < 0)
    throw EnsembleError("ensemble rotation is not a rotation matrix");
  const Eigen::Vector3d& p = measured.position_m;
  const double slack = 0.01;  // [m] tolerance before a pose counts as outside the workspace
  if ((p.array() < limits.workspace_min_m.array() - slack).any() ||
      (p.array() > limits.workspace_max_m.array() + slack).any()) {
    std::ostringstream m;
    m << "measured tool position (" << p.transpose() << ") m is outside the workspace";
    throw EnsembleError(m.str());
  }
  StepPlan plan;
  std::ostringstream note;
  Eigen::Vector3d dp = action.translation_mm * (gain * 1e-3);
  const double len = dp.norm();
  if (len > limits.max_translation_m) {
    dp *= limits.max_translation_m / len;
    plan.clamped_translation = true;
    note << "translation " << len * 1e3 << " mm clamped to " << limits.max_translation_m * 1e3
         << " mm; ";
  }
  Eigen::AngleAxisd aa(action.rotation);
  double angle = aa.angle() * gain;
  if (angle > limits.max_rotation_rad) {
    angle = limits.max_rotation_rad;
    plan.clamped_rotation = true;
    note << "rotation " << aa.angle() * gain << " rad clamped to " << angle << " rad; ";
  }
  Eigen::Vector3d target = p + dp;
  Eigen::Vector3d bounded =
      target.cwiseMax(limits.workspace_min_m).cwiseMin(limits.workspace_max_m);
  if ((bounded - target).norm() > 0) {
    plan.clamped_workspace = true;
    note << "goal held inside the workspace box; ";
  }
  const Eigen::Matrix3d dr = Eigen::AngleAxisd(angle, aa.axis()).toRotationMatrix();
  plan.goal.position_m = bounded;
  plan.goal.orientation =
      Eigen::Quaterniond(dr * measured.orientation.normalized().toRotationMatrix()).normalized();
  // The clamp holds between the command and the tool as measured, whatever the inputs.
  const double commanded = plan.goal.orientation.angularDistance(measured.orientation.normalized());
  if (!(commanded <= limits.max_rotation_rad + 1e-9)) {
    std::ostringstream m;
    m << "planned rotation " << commanded << " rad from the tool exceeds max_rotation_rad "
      << limits.max_rotation_rad;
    throw EnsembleError(m.str());
  }
  plan.applied_translation_m = bounded - p;
  plan.applied_rotation_rad = angle;
  plan.note = note.str();
  return plan;
}

}  // namespace tissueguard
