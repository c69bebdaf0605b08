#pragma once
#include <Eigen/Geometry>

namespace tissueguard {

/// A rigid pose in SI units: position in metres, orientation as a unit quaternion
/// (x, y, z, w as on the dVRK's CRTK topics). Which frame it is in is stated where it is used.
struct Pose {
  Eigen::Vector3d position_m{Eigen::Vector3d::Zero()};
  Eigen::Quaterniond orientation{Eigen::Quaterniond::Identity()};

  Eigen::Isometry3d isometry() const {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = orientation.normalized().toRotationMatrix();
    t.translation() = position_m;
    return t;
  }
  static Pose from_isometry(const Eigen::Isometry3d& t) {
    Pose p;
    p.position_m = t.translation();
    p.orientation = Eigen::Quaterniond(t.rotation()).normalized();
    return p;
  }
  bool finite() const { return position_m.allFinite() && orientation.coeffs().allFinite(); }
};

}  // namespace tissueguard
