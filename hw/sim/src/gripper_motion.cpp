#include "tissueguard/hw/sim/gripper_motion.h"

#include <algorithm>
#include <cmath>

namespace tissueguard::hw::sim {

double rotation_angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a.transpose() * b).trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c);
}

GripperMotion::GripperMotion(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to,
                             const MotionLimits& l)
    : from_(from), to_(to) {
  const double d = (to.translation() - from.translation()).norm();
  const double a = rotation_angle(from.rotation(), to.rotation());
  int n = l.min_steps;
  n = std::max(n, static_cast<int>(std::ceil(d / l.max_step_m - 1e-9)));
  n = std::max(n, static_cast<int>(std::ceil(a / l.max_step_rad - 1e-9)));
  if (d < 1e-9 && a < 1e-9) n = 0;
  steps_ = n;
}

Eigen::Isometry3d GripperMotion::at(double s) const {
  s = std::clamp(s, 0.0, 1.0);
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  const Eigen::Quaterniond qa(from_.rotation()), qb(to_.rotation());
  p.linear() = qa.slerp(s, qb).normalized().toRotationMatrix();
  p.translation() = (1 - s) * from_.translation() + s * to_.translation();
  return p;
}

Eigen::Isometry3d GripperMotion::next() {
  if (step_ >= steps_) return to_;
  ++step_;
  return step_ == steps_ ? to_ : at(double(step_) / steps_);
}

Eigen::Isometry3d step_towards(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to,
                               double max_m, double max_rad) {
  const double d = (to.translation() - from.translation()).norm();
  const double a = rotation_angle(from.rotation(), to.rotation());
  double s = 1.0;
  if (d > max_m) s = std::min(s, max_m / d);
  if (a > max_rad) s = std::min(s, max_rad / a);
  GripperMotion m(from, to, MotionLimits{1e9, 1e9, 1});
  return m.at(s);
}

}  // namespace tissueguard::hw::sim
